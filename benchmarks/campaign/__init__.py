"""The GPU campaign's library; benchmarks/gpu_campaign.py is its command line and says what the campaign does.

  sizes.py     what a job is: the half box, the dimension, the precisions, and a run's particles and time steps
  cost.py      the cost model: seconds per step from what was measured, else ASSUMED rates
  plan.py      the jobs with their estimates, and the budget allocated among them (R/dx per group, drops)
  run.py       the stages: each job a child process under a timeout, re-planned with what it measured
  report.py    the record (campaign.json, campaign.md): provenance, device, tables
  pictures.py  throughput.png, cases.png and final_states.png, with matplotlib only (no pyvista)

Imported as `campaign` by benchmarks/gpu_campaign.py, which puts its folder first on sys.path.
"""
