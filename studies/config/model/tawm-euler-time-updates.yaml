# TAWM-Euler as trained by default, given the baseline's simulated time and its updates: the
# second budget of the final test (issue 43). Train it with `main_job.py --simulated-time
# SECONDS --equal-updates`: each run takes the steps whose data span SECONDS of simulated time
# under its own Δt draws, and makes the updates of a run of total_steps (its updates per step
# raised to match), so that it differs from TD-MPC2 neither in experience nor in updates.
defaults:
  - tawm
  - _self_
name: tawm-euler-time-updates
