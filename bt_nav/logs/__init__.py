"""Trial logs with fixed names in a run folder: events.jsonl, summary.json/.csv, track.gpx, trial.geojson."""

EVENTS_FILE = "events.jsonl"
SUMMARY_JSON = "summary.json"
SUMMARY_CSV = "summary.csv"
TRACK_GPX = "track.gpx"
TRIAL_GEOJSON = "trial.geojson"
