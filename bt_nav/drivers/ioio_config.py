"""Settings of an IOIO board: its link, pin map, RC pulses and timeouts; defaults are the lab's robot."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from bt_nav.drivers.ioio_protocol import NUM_PINS


class IoioWiring(BaseModel):
    """Pin map, pulses and timeouts of an IOIO board, without its link; defaults are the lab's robot.

    A hardware file's `motors: {ioio: URL, ...}` takes these fields beside the URL.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    baudrate: int = Field(115200, gt=0, description="Baud rate (ignored by USB CDC and ptys).")
    interface_id: str = Field("IOIO0005", min_length=8, max_length=8)
    throttle_pin: int = Field(3, ge=0, lt=NUM_PINS)
    steering_pin: int = Field(4, ge=0, lt=NUM_PINS)
    pan_pin: int = Field(5, ge=0, lt=NUM_PINS)
    tilt_pin: int = Field(6, ge=0, lt=NUM_PINS)
    pan_us: int = Field(1500, ge=1000, le=2000, description="Camera pan pulse held after setup.")
    tilt_us: int = Field(1500, ge=1000, le=2000, description="Camera tilt pulse held after setup.")
    pwm_frequency_hz: int = Field(50, ge=4, le=10_000, description="RC pulse rate in hertz.")
    sonar_left_pin: int = Field(42, ge=0, lt=NUM_PINS)
    sonar_centre_pin: int = Field(43, ge=0, lt=NUM_PINS)
    sonar_right_pin: int = Field(44, ge=0, lt=NUM_PINS)
    sonar_trigger_pin: int = Field(40, ge=0, lt=NUM_PINS, description="Held high.")
    adc_reference_v: float = Field(3.3, gt=0, description="ADC full-scale voltage.")
    volts_per_inch: float = Field(3.3 / 512, gt=0, description="Sonar output scale (V/in).")
    watchdog_timeout_s: float = Field(0.5, gt=0, description="Neutral after this long silent.")
    handshake_timeout_s: float = Field(5.0, gt=0, description="Wait for ESTABLISH_CONNECTION.")
    request_timeout_s: float = Field(1.0, gt=0, description="Wait for an echo or answer.")
    ready_timeout_s: float = Field(
        0.0, ge=0, description="A command waits this long for setup, then raises LinkDown (0: at once)."
    )
    reconnect_interval_s: float = Field(0.25, gt=0, description="Retry period of a lost port.")


class IoioConfig(IoioWiring):
    """Link, pin map, pulses and timeouts of the IOIO board; defaults are the lab's robot."""

    url: str = Field(description="pyserial URL of the board: a device path, socket://, a pty.")
