# A Monte Carlo study of the controllers side by side on heart motion (drake-aob montecarlo
# --distribution examples/montecarlo_controllers.yaml): the paper's AOB, the robust variant
# aob_feedforward_robust and the tuned baselines, all six on each draw of the tissue (each KB
# parameter x0.5-2, KB, Hunt-Crossley or fractional), noise and heart motion (the synthetic and
# realistic hearts and the in-vivo recording at a drawn heart rate): --runs 24 is four draws.
# Short runs, so that a study of a few dozen runs takes minutes on one worker. Fields not set
# here are the defaults (drake-aob montecarlo --print-distribution).
duration: 5.0
metrics_start: 2.0
motion: {heart: 0.4, realistic_heart: 0.3, invivo: 0.3}
controllers: [aob, aob_feedforward_robust, aob_tuned, aob_elastic, pi, impedance]
