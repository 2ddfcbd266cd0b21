"""The paper's experiments in simulation: protocol, parallel trial runner, statistics, report, sweeps.

`bt-nav experiment paper` runs `protocol.PAPER_CONDITIONS` over many seeds (`runner.run_trials`),
summarises them with confidence intervals (`stats`) and writes `report.md`, `trials.csv` and figures
(`report`, `figures`); `bt-nav experiment sweep` varies one parameter beyond the paper (`sweep`).
"""
