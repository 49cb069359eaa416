# A Monte Carlo study of the controllers side by side on heart motion (drake-aob montecarlo
# --distribution examples/montecarlo_controllers.yaml): the paper's AOB, the recommended
# aob_feedforward and the tuned baselines, each run drawing its controller, tissue (each KB
# parameter x0.5-2, KB, Hunt-Crossley or fractional), noise and heart motion (the synthetic and
# realistic hearts and the in-vivo recording at a drawn heart rate). Short runs, so that a
# study of a few dozen runs takes minutes on one worker. Fields not set here are the defaults
# (drake-aob montecarlo --print-distribution).
duration: 6.0
metrics_start: 2.0
motion: {heart: 0.4, realistic_heart: 0.3, invivo: 0.3}
controller: {aob: 1, aob_feedforward: 1, aob_tuned: 1, aob_elastic: 1, pi: 1, impedance: 1}
