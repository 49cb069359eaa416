# A quick Monte Carlo distribution (overrides of drake-aob montecarlo --print-distribution):
# 2 s runs on breathing motion, errors after 0.5 s, for a first look and for the docs' test.
duration: 2.0
metrics_start: 0.5
motion: breathing
