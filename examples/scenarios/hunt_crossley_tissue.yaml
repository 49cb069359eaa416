# Model mismatch: the simulated phantom is Hunt-Crossley, the controller is designed on the
# paper's Kelvin-Boltzmann PVC model (alpha 5, beta 290, gamma 0.02).
#   drake-aob simulate breathing --scenario examples/scenarios/hunt_crossley_tissue.yaml
tissue:
  model: hunt_crossley
  parameters: {k: 1500.0, lambda: 200.0, n: 1.26}
