"""One scripted solution per task: `solve(executor)` drives a freshly reset env to success."""
