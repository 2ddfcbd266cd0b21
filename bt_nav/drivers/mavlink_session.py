"""Who drives an ArduPilot Rover: bt_nav's control of it, set up, supervised and handed back.

`RoverSession` keeps whether bt_nav may send overrides now and sets the vehicle up for it: MANUAL
(MAV_CMD_DO_SET_MODE) and armed (MAV_CMD_COMPONENT_ARM_DISARM), each to its COMMAND_ACK; an arming
refusal is `ArmingRefused` with the ACK's result and the vehicle's "PreArm: ..." STATUSTEXT.

Supervision: a HEARTBEAT after a drop (none for `heartbeat_timeout_s`) starts a new link session, and
the keeper thread sets the vehicle up again: the message rates (it may have rebooted), MANUAL (a
failsafe may have switched it to HOLD or RTL), and arming again if it came back disarmed. bt_nav armed
it and lost the link while it drove, so a failsafe disarmed it; `rearm_after_link_drop: false` leaves it
disarmed instead, the link stays down and the runner ends the mission `link_lost`. A vehicle that is
disarmed, or leaves the mode bt_nav set, while HEARTBEATs keep coming was taken over (an RC switch,
another GCS, a failsafe of its own): bt_nav never takes it back and says so (`check_drivable`).

Hand-back (`hand_back`, on every way out): neutral, then the channels released (0), then disarm or
HOLD (`on_exit`), so no override is left standing.
"""

from __future__ import annotations

import logging
import threading

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from bt_nav.blackboard.command import PULSE_NEUTRAL_US
from bt_nav.clock import Clock, WallClock
from bt_nav.drivers import mavlink_messages as out
from bt_nav.drivers.mavlink_client import JOIN_S, MavlinkClient
from bt_nav.drivers.mavlink_config import MavlinkConfig
from bt_nav.drivers.mavlink_decoder import enum_name, mode_name
from bt_nav.drivers.mavlink_state import Heartbeat
from bt_nav.errors import ArmingRefused, DriverError, LinkDown

log = logging.getLogger(__name__)
_wall = WallClock()
"""Wall time for the threads' own pacing (readings are stamped by the injected clock)."""

MANUAL, HOLD, GUIDED = mavlink.ROVER_MODE_MANUAL, mavlink.ROVER_MODE_HOLD, mavlink.ROVER_MODE_GUIDED
CUSTOM_MODE = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
"""DO_SET_MODE param1: the mode is param2, the autopilot's own mode number."""
KEEPER_PERIOD_S = 0.1
RETRY_S = 1.0
"""The keeper's pause after a setup that failed."""
STATUSTEXT_WAIT_S = 0.3
"""After an arming refusal, how long to wait for the STATUSTEXT that says why, if none came yet."""
ARMING_PREFIXES = ("PreArm", "Arm")
"""How ArduPilot begins the STATUSTEXT of a failed arming check."""
OK = mavlink.MAV_RESULT_ACCEPTED


def result_name(result: int) -> str:
    """A MAV_RESULT's name (`MAV_RESULT_FAILED`)."""
    return enum_name("MAV_RESULT", result)


class RoverSession:
    """bt_nav's control of one ArduPilot Rover, over its client (whose lock guards both).

    Args:
        config: Channels, timeouts, rates, exit action and re-arm policy.
        clock: The clock the client stamps with.
    """

    def __init__(self, config: MavlinkConfig, clock: Clock) -> None:
        self._config = config
        self._url = config.url
        self._clock = clock
        self.client = MavlinkClient(config, clock, self._on_heartbeat)
        self.lock = self.client.changed
        self.driving = False  # armed by bt_nav: overrides may be sent, hand_back() is due
        self.ready = False  # set up on the current link session: overrides may be sent now
        self.guided = False
        self.closed = False
        self._expected_modes = frozenset({MANUAL})  # two while a mode change is under way
        self._taken_over: str | None = None
        self._setup_error: str | None = None  # why the latest setup after a drop failed
        self._rates_due = False  # a new link session: the vehicle may have rebooted and lost them
        self._sessions = 0  # link sessions begun: a HEARTBEAT after each drop begins one
        self._keeper: threading.Thread | None = None

    def set_up(self, first: bool) -> None:
        """MANUAL and armed, then neutral; `first=False` after a link drop (rates again, re-arm policy).

        Ready only if no new drop began meanwhile (else the keeper sets the next session up).
        """
        with self.lock:
            beat, rates_due, session = (
                self.client.state.heartbeat,
                self._rates_due and not first,
                self._sessions,
            )
            assert beat is not None
        if rates_due:
            self.request_rates()
            with self.lock:
                self._rates_due = False
        if not beat.armed and not first and not self._config.rearm_after_link_drop:
            with self.lock:
                self._setup_error = "it came back disarmed, and rearm_after_link_drop is off"
            raise DriverError(f"{self._url}: {self._setup_error}")
        if beat.custom_mode != MANUAL:
            self.change_mode(MANUAL)
        if not beat.armed:
            self._arm()
        with self.lock:
            self.driving, self.guided, self._expected_modes = True, False, frozenset({MANUAL})
        self.send_pulses(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)
        with self.lock:
            self.ready = session == self._sessions
            self._setup_error = None

    def request_rates(self) -> None:
        """Ask for each message bt_nav reads at its configured rate (a refusal is logged)."""
        cfg = self._config
        rates = {
            "GLOBAL_POSITION_INT": cfg.position_rate_hz,
            "GPS_RAW_INT": cfg.gps_raw_rate_hz,
            "VFR_HUD": cfg.vfr_hud_rate_hz,
            "ATTITUDE": cfg.attitude_rate_hz,
            "DISTANCE_SENSOR": cfg.rangefinder_rate_hz,
            "RC_CHANNELS": cfg.rc_channels_rate_hz,
        }
        for name, rate_hz in rates.items():
            message_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
            result = self.client.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / rate_hz)
            if result != OK:
                log.warning(
                    "%s: the vehicle refused %s at %s Hz: %s", self._url, name, rate_hz, result_name(result)
                )

    def change_mode(self, mode: int) -> None:
        """Switch to an ArduPilot Rover mode; a HEARTBEAT showing either mode is fine meanwhile."""
        with self.lock:
            before = self._expected_modes
            self._expected_modes = before | {mode}
        result = self.client.command(mavlink.MAV_CMD_DO_SET_MODE, CUSTOM_MODE, mode)
        with self.lock:
            if result != OK:
                self._expected_modes = before
                raise DriverError(
                    f"{self._url}: the vehicle refused {mode_name(mode)} mode: {result_name(result)}"
                )
            self._expected_modes, self.guided = frozenset({mode}), mode == GUIDED

    def hold_now(self) -> None:
        """Switch to HOLD without waiting for the answer (a stop that must not block).

        As a SET_MODE message, which ArduPilot acknowledges with the message's own id: that answer cannot
        be taken for the answer to a later MAV_CMD_DO_SET_MODE.
        """
        with self.lock:
            self._expected_modes |= {HOLD}
        self.client.send(out.set_mode(self.client.target[0], HOLD))

    def send_pulses(self, throttle_us: int, steering_us: int) -> bool:
        """One RC_CHANNELS_OVERRIDE of throttle and steering; False if the link failed."""
        pulses = {self._config.throttle_channel: throttle_us, self._config.steering_channel: steering_us}
        return self.client.send(out.rc_override(self.client.target, pulses))

    def check_drivable(self) -> None:
        """Raise unless overrides may be sent now (call with the lock held).

        Raises:
            LinkDown: While no HEARTBEAT comes, or the vehicle is being set up again.
            DriverError: If it was taken over, never armed by bt_nav, or closed.
        """
        if self.closed:
            raise DriverError(f"{self._url}: closed")
        if self._taken_over is not None:
            raise DriverError(self._taken_over)
        if not self.driving:
            raise DriverError(f"{self._url}: not armed by bt_nav (open() first)")
        now, beat = self._clock.now(), self.client.state.heartbeat
        if not self.client.state.link_up(now):
            age = f"{now - beat.time_s:.1f} s" if beat is not None else "ever"
            raise LinkDown(f"{self._url}: no vehicle HEARTBEAT for {age}")
        if not self.ready:
            why = f" ({self._setup_error})" if self._setup_error else ""
            raise LinkDown(f"{self._url}: link back, setting the vehicle up again{why}")

    def start_keeper(self) -> None:
        """Start watching the link, to set the vehicle up again after each drop."""
        self._keeper = threading.Thread(
            target=self._keep_loop, name=f"mavlink-keeper {self._url}", daemon=True
        )
        self._keeper.start()

    def stop_keeper(self) -> None:
        """Stop the keeper (and any command it waits on); the link stays open for the hand-back."""
        self.client.stop()
        if self._keeper is not None:
            self._keeper.join(JOIN_S)

    @property
    def taken_over(self) -> bool:
        """Whether someone else took the vehicle over while bt_nav drove it."""
        return self._taken_over is not None

    def hand_back(self) -> str:
        """Neutral, release the overrides, then disarm or HOLD; never raises. Returns what came of it.

        A vehicle taken over is someone else's: its overrides are released and nothing else is sent.
        """
        cfg, client = self._config, self.client
        release = out.rc_release(client.target, (cfg.throttle_channel, cfg.steering_channel))
        if self.taken_over:
            client.send(release)
            log.info("%s: taken over: overrides released, the vehicle left as it is", self._url)
            return "taken over: left as it is"
        self.send_pulses(PULSE_NEUTRAL_US, PULSE_NEUTRAL_US)
        client.send(release)
        command, params, what, done = (
            (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0.0,), "disarm", "disarmed")
            if cfg.on_exit == "disarm"
            else (mavlink.MAV_CMD_DO_SET_MODE, (CUSTOM_MODE, float(HOLD)), "HOLD", "in HOLD")
        )
        with self.lock:
            up = client.state.link_up(self._clock.now())
            self.driving = False
        if not up:
            client.send(out.command_long(client.target, command, 0, *params))
            log.warning("%s: link down at close: %s sent, unconfirmed", self._url, what)
            return f"{what} sent, unconfirmed (link down)"
        try:
            result = client.command(command, *params, interruptible=False)
        except DriverError as error:
            log.warning("%s: %s unconfirmed: %s", self._url, what, error)
            return f"{what} unconfirmed: {error}"
        if result != OK:
            log.warning("%s: the vehicle refused to %s: %s", self._url, what, result_name(result))
            return f"{what} refused: {result_name(result)}"
        return done

    def _arm(self) -> None:
        asked_s = self._clock.now()
        result = self.client.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if result == OK:
            return
        with self.lock:
            self.lock.wait_for(lambda: self._arming_texts(asked_s), STATUSTEXT_WAIT_S)
            reasons = "; ".join(self._arming_texts(asked_s))
        because = f" ({reasons})" if reasons else ""
        raise ArmingRefused(f"{self._url}: the vehicle refused to arm: {result_name(result)}{because}")

    def _arming_texts(self, since_s: float) -> list[str]:
        return [text for text in self.client.texts_since(since_s) if text.startswith(ARMING_PREFIXES)]

    def _on_heartbeat(self, beat: Heartbeat, was_up: bool) -> None:
        """From the reader, lock held: a HEARTBEAT after a drop starts a new session; else check control."""
        if not was_up:
            self.ready, self._rates_due, self._setup_error = False, True, None
            self._sessions += 1
            return
        if not self.ready or (beat.armed and beat.custom_mode in self._expected_modes):
            return
        what = "was disarmed" if not beat.armed else f"switched to {mode_name(beat.custom_mode)}"
        said = self.client.texts_since(beat.time_s - self._config.heartbeat_timeout_s)
        last = f"; it said: {said[-1]!r}" if said else ""
        self._taken_over = (
            f"{self._url}: the vehicle {what} while bt_nav drove it (RC, a GCS or a failsafe){last}"
        )
        self.ready = False
        log.warning("%s", self._taken_over)

    def _keep_loop(self) -> None:
        """Notice a link drop; once HEARTBEATs are back, set the vehicle up again."""
        next_try = 0.0
        while not self.client.stopping.wait(KEEPER_PERIOD_S):
            with self.lock:
                up = self.client.state.link_up(self._clock.now())
                if self.ready and not up:
                    self.ready = False
                    log.warning(
                        "%s: no vehicle HEARTBEAT for %s s: link down",
                        self._url,
                        self._config.heartbeat_timeout_s,
                    )
                again = up and not self.ready and self._taken_over is None and self._setup_error is None
            if not again or _wall.now() < next_try:
                continue
            try:
                self.set_up(first=False)
            except (
                DriverError
            ) as error:  # a refusal or a timeout: try again (the policy's "no": not this session)
                if self.client.stopping.is_set():
                    return
                next_try = _wall.now() + RETRY_S
                log.warning("%s: cannot set the vehicle up again: %s", self._url, error)
                continue
            log.info("%s: link back; MANUAL and armed again", self._url)
