# The static experiment on a contact point 20 % stiffer than the off-line identification:
# the on-line estimator finds beta = 240 N/m and the AOB is re-designed for it.
#   drake-aob simulate static --scenario examples/scenarios/stiffer_tissue_static.yaml --plot s.png
tissue:
  parameters: {alpha: 34.3, beta: 240.0, gamma: 0.024}
