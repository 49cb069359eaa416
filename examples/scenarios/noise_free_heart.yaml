# The beating-heart experiment without sensor noise and with a longer run.
#   drake-aob simulate heart --scenario examples/scenarios/noise_free_heart.yaml
duration: 30.0
sensor: {noise_std: 0.0}
