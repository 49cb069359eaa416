"""Compiled kernels: the per-sample arithmetic of the 1 ms loop as numba functions on flat
float64/int64 arrays, callable from Python and from other compiled functions.

Each module states its kernels' contract: :mod:`~drake_aob.kernels.arm` is the arm model (its
parameters read from Drake's MultibodyPlant); :mod:`~drake_aob.kernels.watchdog` (the link's
stamps), :mod:`~drake_aob.kernels.safety` (the supervisor), :mod:`~drake_aob.kernels.aob` (the
Active Observer; :mod:`~drake_aob.kernels.periodic`, its periodic re-tuning),
:mod:`~drake_aob.kernels.feedforward` (the surface-motion feed-forward) and
:mod:`~drake_aob.kernels.operational_space` (the laws and the command) are the controller's
sample, with :mod:`~drake_aob.kernels.stiffness` (the on-line stiffness estimator), on the small
dense algebra of :mod:`~drake_aob.kernels.linalg`. The LeafSystems of the composed controller
station and the fused cycle call them for their updates; ``run``'s loop makes one call a cycle,
:func:`~drake_aob.kernels.sample.arm_control_sample` (the arm's terms included), and
``simulate``'s compiled controller station one call a sample,
:func:`~drake_aob.kernels.sample.station_sample`.
Only the float path is compiled: where a system linearises (AutoDiffXd), it runs the controller
kernels' Python source (:func:`~drake_aob.kernels.jit.python_source`), and Drake's own plant
stays the arm model.
:func:`~drake_aob.kernels.warmup.warm_up` compiles every controller kernel, or loads it from the
disk cache, whose entries are keyed on every file of this package
(:mod:`~drake_aob.kernels.jit`).
"""

# The package's cache locator, registered before any kernel of the package compiles.
from drake_aob.kernels import jit as _jit  # noqa: F401
