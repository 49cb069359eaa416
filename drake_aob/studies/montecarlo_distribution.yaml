# The default Monte Carlo distribution of `drake-aob montecarlo` (drake_aob.studies.montecarlo).
#
# Each run draws one value of every entry below. A continuous entry is
#   {uniform: [low, high]} or {log_uniform: [low, high]} (both bounds > 0),
# or a plain number (fixed); a discrete entry maps each choice to its weight (the weights are
# normalised), or is one plain name (fixed).

# Simulated time of each run and where its errors start, s.
duration: 10.0
metrics_start: 4.0

# The simulated tissue against the design's (the controller keeps its design): factors on the
# design tissue's Kelvin-Boltzmann alpha (damping), beta (stiffness) and gamma (relaxation time
# constant) ...
alpha_factor: {log_uniform: [0.5, 2.0]}
beta_factor: {log_uniform: [0.5, 2.0]}
gamma_factor: {log_uniform: [0.5, 2.0]}
# ... and its model family: a Hunt-Crossley or fractional tissue is the one of that family
# fitted to a relaxation test of the KB tissue drawn above (drake_aob.tissue.specimens).
tissue_family: {kelvin_boltzmann: 0.6, hunt_crossley: 0.2, fractional: 0.2}

# Force-sensor noise, N (standard deviation).
noise_std: {uniform: [0.0, 0.04]}

# Surface motion: the paper's breathing and synthetic heart, the realistic heart generator
# (beat-to-beat variability, drawn from the run's seed), or the shipped in-vivo and phantom
# recordings (invivo, phantom: played faster or slower so that their heartbeat is at the drawn
# rate, which a periodic controller is given); the heart rate is the preset's 1.2 Hz times a
# factor.
motion: {breathing: 0.4, heart: 0.3, realistic_heart: 0.3}
heart_rate_factor: {uniform: [0.8, 1.25]}

# The controller, by name (drake-aob simulate --controller), with its design; or, to compare
# controllers on the same draws, a list of them (controllers: [aob, aob_feedforward]): the
# runs then go by groups of one draw of everything else, run with each listed controller in
# turn, and controller is not drawn.
controller: aob
controllers: []

# Faults: an error of the measured tool position, m (what the feed-forward, the estimators,
# the impedance law and the safety supervisor read): a bias along z and white noise per axis
# and sample (a tool-position fault, drake_aob/faults.py), appearing half-way through the
# measured window and lasting to the end; none where both are 0. The bias may be negative
# (uniform: [-0.001, 0.001]).
tool_position_bias: 0.0
tool_position_noise_std: 0.0

# A run succeeds when its loop is stable, it never exceeds max_force_N and it compensates at
# least min_compensation of the motion (p2p compensation ratio).
success:
  max_force_N: 5.0
  min_compensation: 0.5
