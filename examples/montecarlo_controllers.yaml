# A paired Monte Carlo study of the controllers on heart motion (drake-aob montecarlo
# --distribution examples/montecarlo_controllers.yaml): the paper's AOB, the two feed-forward
# designs (aob_feedforward and its robust variant aob_feedforward_robust) and the two tuned
# baselines, all five on each draw of the tissue (each KB parameter x0.5-2, KB, Hunt-Crossley
# or fractional), noise and heart motion (the synthetic and realistic hearts and the in-vivo
# recording at a drawn heart rate): --runs counts every run, five per draw (--runs 150: thirty
# draws). Short runs (4 s, errors after 1.5 s: the start-up is measured, where the robust
# variant is slower), 30-90 s each on one worker of a busy 2-core machine.
# Fields not set here are the defaults (drake-aob montecarlo --print-distribution).
duration: 4.0
metrics_start: 1.5
motion: {heart: 0.4, realistic_heart: 0.3, invivo: 0.3}
controllers: [aob, aob_feedforward, aob_feedforward_robust, aob_tuned, impedance]
