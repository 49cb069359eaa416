"""The discrete Active Observer force controller, with on-line stiffness re-design and, for the
periodic AOB, on-line re-tuning to the respiration and heart rates."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.design.active_observer import (
    ActiveObserverDesign,
    aob_parameters,
    bumpless_estimate,
    carried_estimate,
)
from drake_aob.design.adaptation import AdaptedDesigns, tissue_key
from drake_aob.design.periodic import (
    RATE_SOURCES,
    design_rates,
    periodic_parameters,
    retuned_disturbance,
)
from drake_aob.errors import (
    InvalidParameterError,
    require_finite_signals,
    require_non_negative,
    require_positive,
)
from drake_aob.kernels import aob as kernel
from drake_aob.kernels import periodic as periodic_kernel
from drake_aob.kernels.jit import python_source
from drake_aob.tissue.models import KelvinBoltzmann


@dataclass(frozen=True)
class RedesignPolicy:
    """When the controller re-designs itself for a new stiffness estimate.

    Every ``period`` seconds, if the estimate differs from the beta in use by more than
    ``deadband`` (relative), the plant matrices, ``L``, ``N`` and the Kalman gain are recomputed
    for it with the same closed-loop poles, without a bump in ``u``.

    The default period, 0.1 s, is fast against the estimate (which converges within about a
    second and then tracks stiffness that changes as slowly as a probe slides over tissue), and
    it bounds the re-designs to one per period, whatever the estimate does (what one costs:
    ``benchmarks/bench_design.py``). The 1 % dead band keeps force-sensor noise in the estimate
    from triggering re-designs that change nothing: a 1 % stiffness error moves the phase margin of
    the paper's designs by 0.13-0.22 deg and the gain margin by under 1.5 % (``drake-aob margins
    --case beta``).

    An estimate more than ``trusted_factor`` away from the nominal design's beta (either way)
    is not designed for: the design in use holds (an estimator that has lost the tissue must not
    take the loop with it).
    """

    period: float = 0.1
    deadband: float = 0.01
    trusted_factor: float = 4.0

    def __post_init__(self) -> None:
        require_positive("redesign period", self.period, "s")
        if not self.trusted_factor > 1.0:
            raise InvalidParameterError("redesign trusted_factor", self.trusted_factor, "> 1")
        require_non_negative("redesign deadband", self.deadband)


@dataclass(frozen=True)
class RetunePolicy:
    """How the periodic AOB follows the respiration and heart rates on its rate inputs.

    Every sample the oscillators turn at the rates on the inputs (clipped to ``rate_limits``), and
    on a change each phasor is carried to the new rate as the same surface displacement
    (:func:`~drake_aob.design.periodic.carry_oscillators`): no jump in the motion the AOB
    represents. The Kalman gain is recomputed (one Riccati equation of the whole augmented state)
    when a rate has moved by more than ``gain_tolerance`` from the rates of the gain in
    use, checked every ``period``; the 2 % default keeps heart-rate variability from recomputing
    it. A change of more than ``boost_threshold`` (an arrhythmia, an estimate catching up) also
    multiplies the oscillators' covariance by ``boost_factor`` for ``boost_duration`` seconds, so
    that the AOB re-learns the motion's phases quickly: 20x keeps PM 38 deg and GM 6.7 on the
    nominal tissue for the default tuning (``examples/periodic_aob.py`` prints the margins).
    """

    period: float = 0.1
    gain_tolerance: float = 0.02
    rate_limits: tuple[tuple[float, float], ...] = ((0.05, 1.0), (0.5, 4.0))
    boost_threshold: float = 0.05
    boost_factor: float = 20.0
    boost_duration: float = 1.5

    def __post_init__(self) -> None:
        require_positive("retune period", self.period, "s")
        require_non_negative("retune gain_tolerance", self.gain_tolerance)
        require_positive("retune boost_factor", self.boost_factor)
        require_non_negative("retune boost_duration", self.boost_duration, "s")

    def parameters(self, design: ActiveObserverDesign) -> np.ndarray:
        """The parameter vector of the periodic kernels (:mod:`drake_aob.kernels.periodic`)
        of this policy on the periodic ``design``."""
        return periodic_parameters(
            design,
            gain_tolerance=self.gain_tolerance,
            boost_threshold=self.boost_threshold,
            boost_duration=self.boost_duration,
            rate_limits=self.rate_limits,
        )


# float and AutoDiffXd only: the arithmetic is not symbolic (Expression is not offered).
@TemplateSystem.define("AobForceController_", T_list=[float, AutoDiffXd])
def AobForceController_(T):
    class Impl(LeafSystem_[T]):
        """Active Observer force controller (paper Section 4), a 1 ms discrete system.

        Its periodic update runs one sample of the AOB's kernel
        (:func:`~drake_aob.kernels.aob.aob_step`: compiled on floats, its Python source on
        AutoDiffXd) on the state ``[x_hat_a; u]`` and holds ``u`` until the next sample. With
        a re-design policy it also reads a stiffness estimate and re-designs for it
        (:class:`RedesignPolicy`), shifting the active state so that ``u`` does not jump. A
        periodic design (:mod:`drake_aob.design.periodic`) with a :class:`RetunePolicy` reads
        the respiration and heart rates and turns its oscillators at them (the periodic
        kernels, :mod:`~drake_aob.kernels.periodic`, with the design of the Kalman gain in
        use chosen in Python). With ``adaptation``
        (:class:`~drake_aob.design.adaptation.AdaptedDesigns`, shared with a
        :class:`~drake_aob.systems.tissue_adaptation.TissueAdaptationSystem`) it reads the
        tissue in use and, when it changes, switches without a bump in ``u`` or in the forces
        it predicts (:func:`~drake_aob.design.active_observer.carried_estimate`) to the design
        made for it there: the design whose margins the adaptation checked (re-tuned to the
        rates on top, with a re-tune policy).

        With ``anti_windup`` it also reads the control the axis actually applied (after the
        clamp of the operational-space law or a supervisor's override, less any feed-forward):
        where it differs from its own, the observer predicts with the applied one, so that the
        active state estimates the real disturbance instead of winding up while the command
        saturates. Where they agree (the linear loop the margins analyse) nothing changes.
        With ``supervised`` it reads whether a safety supervisor keeps it in contact (engaged,
        or holding through a sensor fault, when it is fed its own prediction and its estimate,
        the periodic AOB's oscillators included, runs on); while not (retracting or
        approaching), it rests at the force it reads under the applied control, so that it
        takes over again without a bump.

        Input ports:   measured_force y (N), desired_force r (N),
                       stiffness_estimate beta (N/m; only with a re-design policy),
                       tissue_in_use [alpha (N s/m), beta (N/m), gamma (s)] (only with
                       adaptation),
                       respiration_rate, heart_rate (Hz; only with a re-tune policy),
                       applied_control (m/s^2; with anti_windup), in_contact (1/0; supervised)
        Output ports:  control u (m/s^2), state_estimate x_hat (OCF states),
                       active_state H_d d_hat (m/s^2, the input-equivalent disturbance estimate),
                       force_prediction (N, the model's force at the next sample)
        State:         one discrete group [x_hat_a; u; beta in use] (+, with a re-tune policy,
                       the rates of the Kalman gain in use and the rates the oscillators turn
                       at) (+, with adaptation, the alpha and gamma in use), updated every T
                       (offset 0)

        Args:
            design: the nominal :class:`ActiveObserverDesign`.
            redesign: optional :class:`RedesignPolicy` (float only).
            retune: optional :class:`RetunePolicy` (float only; a periodic design).
            anti_windup: read the applied control (float only).
            supervised: read the supervisor's engagement (float only; needs anti_windup).
            adaptation: optional :class:`~drake_aob.design.adaptation.AdaptedDesigns` whose
                base is ``design`` (float only; not with a re-design policy).
        """

        def _construct(
            self,
            design: ActiveObserverDesign,
            redesign: RedesignPolicy | None = None,
            retune: RetunePolicy | None = None,
            anti_windup: bool = False,
            supervised: bool = False,
            adaptation: AdaptedDesigns | None = None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter=converter)
            if (anti_windup or supervised) and T is not float:
                raise InvalidParameterError(
                    "anti_windup/supervised", "on", "off for AutoDiffXd (the linear loop)"
                )
            if supervised and not anti_windup:
                raise InvalidParameterError("supervised", True, "used with anti_windup")
            if (redesign is not None or retune is not None or adaptation is not None) and (
                T is not float
            ):
                raise InvalidParameterError(
                    "redesign/retune/adaptation",
                    "on",
                    "off for AutoDiffXd (the design is float-only: freeze beta and the rates "
                    "to linearise)",
                )
            if retune is not None and design.disturbance.layout is None:
                raise InvalidParameterError("retune", "on", "used with a periodic AOB design")
            if adaptation is not None:
                if redesign is not None:
                    raise InvalidParameterError(
                        "adaptation", "with a re-design policy", "one of the two"
                    )
                if adaptation.policy.base is not design or adaptation.rates is not None:
                    raise InvalidParameterError(
                        "adaptation",
                        "another base design or rates",
                        "made for this controller's design at its own rates",
                    )
            self.adaptation = adaptation
            self.design = design
            self.redesign = redesign
            self.retune = retune
            self.anti_windup = anti_windup
            self.supervised = supervised
            # The kernels' parameters of the nominal design (its rest direction, force prediction).
            self.parameters = aob_parameters(design)
            # The parameters of the design in use, kept while beta holds.
            tissue = design.plant.tissue
            # (alpha, beta, gamma) of the design; an elastic design has beta alone (it never
            # switches: no re-design, no adaptation).
            self._nominal = (
                tissue_key(tissue)
                if isinstance(tissue, KelvinBoltzmann)
                else (math.nan, float(design.plant.stiffness), math.nan)
            )
            self._tissue_in_use, self._parameters_in_use = self._nominal, self.parameters
            self._step = kernel.aob_step if T is float else python_source(kernel.aob_step)
            self._period = design.plant.sample_period
            self._redesign_every = (
                None if redesign is None else max(1, round(redesign.period / self._period))
            )
            # The design in use follows the state (not fixed) with either.
            self._switching = redesign is not None or adaptation is not None
            self._retune_every = (
                None if retune is None else max(1, round(retune.period / self._period))
            )
            n = design.num_states
            self._n = n
            initial = [*np.zeros(n + 1), design.plant.stiffness]
            if retune is not None:
                # [rates of the Kalman gain in use; rates the oscillators turn at]
                rates = design_rates(design)
                initial += [rates[source] for source in RATE_SOURCES] * 2 + [-1.0]
                #: The periodic kernels' parameters (:meth:`RetunePolicy.parameters`).
                self.retune_parameters = retune.parameters(design)
            # Where the alpha and gamma in use are (beta is at n + 1), with adaptation.
            self._alpha_gamma = None
            if adaptation is not None:
                self._alpha_gamma = (len(initial), len(initial) + 1)
                initial += [design.plant.tissue.alpha, design.plant.tissue.gamma]
            self.DeclareDiscreteState(np.array(initial))
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
            self._measured_force = self.DeclareVectorInputPort("measured_force", 1)
            self._desired_force = self.DeclareVectorInputPort("desired_force", 1)
            if redesign is not None:
                self._stiffness_estimate = self.DeclareVectorInputPort("stiffness_estimate", 1)
            if adaptation is not None:
                self._tissue_input = self.DeclareVectorInputPort("tissue_in_use", 3)
            if retune is not None:
                self._rate_inputs = [
                    self.DeclareVectorInputPort(f"{source}_rate", 1) for source in RATE_SOURCES
                ]
            if anti_windup:
                self._applied_control = self.DeclareVectorInputPort("applied_control", 1)
            if supervised:
                self._in_contact = self.DeclareVectorInputPort("in_contact", 1)
            state = {self.xd_ticket()}
            self.DeclareVectorOutputPort(
                "control", 1, self._calc_control, prerequisites_of_calc=state
            )
            plant_states = design.plant.discrete.num_states
            self.DeclareVectorOutputPort(
                "state_estimate",
                plant_states,
                self._calc_state_estimate,
                prerequisites_of_calc=state,
            )
            self.DeclareVectorOutputPort(
                "active_state", 1, self._calc_active_state, prerequisites_of_calc=state
            )
            self.DeclareVectorOutputPort(
                "force_prediction", 1, self._calc_force_prediction, prerequisites_of_calc=state
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other.design,
                other.redesign,
                other.retune,
                other.anti_windup,
                other.supervised,
                other.adaptation,
                converter=converter,
            )

        def _update(self, context, discrete_state):
            time = context.get_time()
            discrete_state.set_value(
                self.advance(
                    context.get_discrete_state_vector().CopyToVector(),
                    time,
                    self._measured_force.Eval(context)[0],
                    self._desired_force.Eval(context)[0],
                    applied=self._applied_control.Eval(context)[0] if self.anti_windup else None,
                    in_contact=(
                        self._in_contact.Eval(context)[0] > 0.5 if self.supervised else True
                    ),
                    # Read at the re-design samples only: the estimator's output is a callback.
                    stiffness_estimate=(
                        self._stiffness_estimate.Eval(context)[0]
                        if self._redesign_due(time)
                        else None
                    ),
                    # Read at every sample: the adaptation's output is of its state.
                    tissue_in_use=(
                        self._tissue_input.Eval(context) if self.adaptation is not None else None
                    ),
                    rates=(
                        None
                        if self.retune is None
                        else [port.Eval(context)[0] for port in self._rate_inputs]
                    ),
                )
            )

        def advance(
            self,
            state,
            time: float,
            y,
            r,
            *,
            applied=None,
            in_contact: bool = True,
            stiffness_estimate=None,
            tissue_in_use=None,
            rates=None,
        ) -> np.ndarray:
            """The state after the sample at ``time`` (s) of the state ``state``: what the
            update computes from its inputs' values (``y``, ``r`` N; the ``applied`` control
            with anti_windup, m/s^2; ``in_contact`` when supervised; the
            ``stiffness_estimate`` at a re-design sample, N/m; the ``tissue_in_use`` with
            adaptation, [alpha, beta, gamma]; the respiration and heart ``rates`` with a
            re-tune policy, Hz), for a caller that runs this sample itself."""
            if T is float and not (math.isfinite(y) and math.isfinite(r)):
                require_finite_signals(time, measured_force=y, desired_force=r)
            state = np.array(state)
            new = np.empty_like(state)
            applied_value = math.nan if applied is None else applied
            if self.retune is not None:
                self._periodic_update(time, rates, state, new, y, r, applied_value)
            else:
                self._step(self.parameters_of(state), state, y, r, applied_value, True, new)
            if tissue_in_use is not None:
                self._switch(tissue_key(tissue_in_use), new, r)
            else:
                self.redesign_sample(time, stiffness_estimate, new, r)
            if self.supervised and not in_contact:
                self.rest(new, y, applied)
            return new

        def redesign_sample(self, time: float, stiffness_estimate, new, r) -> bool:
            """At a re-design sample (every :attr:`RedesignPolicy.period`), re-design the
            sample's new state ``new`` (in place) for the ``stiffness_estimate`` (N/m) if it
            calls for it, shifting the active state so that ``u`` holds at the desired force
            ``r`` (N); whether the design in use changed (never without a policy)."""
            if not self._redesign_due(time):
                return False
            before = new[self._n + 1]
            self._maybe_redesign(stiffness_estimate, new, r)
            return new[self._n + 1] != before

        def rest(self, new, y, applied) -> None:
            """Moved by the supervisor: the sample's new state ``new`` (in place) at rest at
            the force ``y`` (N) it reads under the ``applied`` control (m/s^2), so that it
            takes over again from a consistent, unwound state
            (:func:`~drake_aob.kernels.aob.resting_estimate` of the design in use)."""
            kernel.resting_estimate(self.parameters_of(new), y, applied, new)
            new[self._n] = applied

        def _redesign_due(self, time: float) -> bool:
            return (
                self._redesign_every is not None
                and round(time / self._period) % self._redesign_every == 0
            )

        def _periodic_update(self, time, rate_inputs, state, new, y, r, applied):
            rates = np.empty(len(RATE_SOURCES) + periodic_kernel.NUM_RETUNED)
            rates[: len(RATE_SOURCES)] = rate_inputs
            self.retuned_rates(time, state, rates)
            periodic_kernel.periodic_step(
                self.step_parameters(state, time, rates),
                self.retune_parameters,
                state,
                rates,
                y,
                r,
                applied,
                new,
            )

        def retuned_rates(self, time: float, state, rates) -> None:
            """The gain's rates (Hz) and the boost's end (s) after the sample at ``time`` of
            the state ``state`` into ``rates``' entries after the rate inputs (its first
            :data:`~drake_aob.kernels.periodic.NUM_RATES`): checked every re-tune period
            (:func:`~drake_aob.kernels.periodic.retune_decision`), the state's between."""
            retuned = rates[periodic_kernel.NUM_RATES :]
            if round(time / self._period) % self._retune_every == 0:
                periodic_kernel.retune_decision(self.retune_parameters, state, time, rates, retuned)
            else:
                begin = self._n + 2 + periodic_kernel.GAIN_RATES
                retuned[: periodic_kernel.NUM_RATES] = state[
                    begin : begin + periodic_kernel.NUM_RATES
                ]
                retuned[-1] = state[self._n + 2 + periodic_kernel.BOOST_END]

        def step_parameters(self, state, time: float, rates) -> np.ndarray:
            """The AOB kernels' parameters of the design whose Kalman gain the periodic
            step at ``time`` runs: the tissue in use in ``state``, the gain's rates and the
            boost of ``rates`` (:meth:`retuned_rates`'s)."""
            count = periodic_kernel.NUM_RATES
            return self._cached_step_parameters(
                self._tissue_of(state),
                tuple(rates[count : 2 * count].tolist()),
                bool(time < rates[2 * count]),
            )

        @functools.lru_cache(maxsize=16)  # noqa: B019
        def _cached_step_parameters(
            self, tissue: tuple[float, float, float], rates: tuple[float, ...], boosted: bool
        ) -> np.ndarray:
            design = self._cached_design(tissue, rates, boosted)
            return self.parameters if design is self.design else aob_parameters(design)

        def _maybe_redesign(self, estimate, new, reference):
            """At a re-design sample: re-design for the stiffness ``estimate`` if it calls for
            it."""
            n = self._n
            current = new[n + 1]
            nominal, factor = self.design.plant.stiffness, self.redesign.trusted_factor
            trusted = nominal / factor <= estimate <= nominal * factor
            if not (abs(estimate - current) > self.redesign.deadband * current and trusted):
                return
            alpha, _, gamma = self._nominal
            self._switch((alpha, float(estimate), gamma), new, reference)

        def _switch(self, tissue: tuple[float, float, float], new, reference) -> None:
            """Switch the sample's new state ``new`` to the design for ``tissue`` (no change
            if it is the tissue in use), shifting the active state so that ``u`` holds."""
            current = self._tissue_of(new)
            if tissue == current:
                return
            n = self._n
            rates = (
                tuple(float(g) for g in new[n + 2 : n + 2 + len(RATE_SOURCES)])
                if self.retune is not None
                else None
            )
            old, fresh = self._design_for(current, rates), self._design_for(tissue, rates)
            # The adaptation carries the plant state to the new model (the same forces
            # predicted); the re-design for beta keeps it (its published figures).
            transfer = bumpless_estimate if self.adaptation is None else carried_estimate
            new[:n] = transfer(old, fresh, new[:n], reference)
            new[n + 1] = tissue[1]
            if self._alpha_gamma is not None:
                new[list(self._alpha_gamma)] = tissue[0], tissue[2]

        def _tissue_of(self, state) -> tuple[float, float, float]:
            """The ``(alpha, beta, gamma)`` in use in ``state`` (the nominal alpha and gamma
            without adaptation)."""
            if self._alpha_gamma is None:
                return (self._nominal[0], float(state[self._n + 1]), self._nominal[2])
            alpha, gamma = self._alpha_gamma
            return (float(state[alpha]), float(state[self._n + 1]), float(state[gamma]))

        def _design_for(
            self,
            tissue: tuple[float, float, float],
            rates: tuple[float, ...] | None = None,
            boosted: bool = False,
        ) -> ActiveObserverDesign:
            # One cache key per design: lru_cache keys f(b) and f(b, None) apart, which made
            # every re-design compute its design twice.
            return self._cached_design(tissue, rates, bool(boosted))

        @functools.lru_cache(maxsize=16)  # noqa: B019 (a few designs per system, kept alive)
        def _cached_design(
            self, tissue: tuple[float, float, float], rates: tuple[float, ...] | None, boosted: bool
        ) -> ActiveObserverDesign:
            plant, base = self.design.plant, self.design
            if tissue != self._nominal:
                if self.adaptation is not None:
                    # The design the adaptation checked (its plant and Kalman gain).
                    base = self.adaptation.design(tissue).controller
                    plant = base.plant
                else:
                    plant = plant.with_tissue(KelvinBoltzmann(*tissue))
            disturbance = self.design.disturbance
            if rates is not None and (
                boosted or rates != tuple(design_rates(self.design)[s] for s in RATE_SOURCES)
            ):
                disturbance = retuned_disturbance(
                    self.design.disturbance,
                    dict(zip(RATE_SOURCES, rates, strict=True)),
                    self._period,
                    self.retune.boost_factor if boosted else 1.0,
                )
            if plant is base.plant and disturbance is self.design.disturbance:
                return base
            return self.design.retuned(plant=plant, disturbance=disturbance)

        @functools.lru_cache(maxsize=16)  # noqa: B019
        def _cached_parameters(self, tissue: tuple[float, float, float]) -> np.ndarray:
            design = self._cached_design(tissue, None, False)
            return self.parameters if design is self.design else aob_parameters(design)

        def parameters_of(self, state) -> np.ndarray:
            """The kernels' parameters of the design ``state`` runs: the tissue in use, its
            oscillators at the design's rates (the nominal design's without a switch: float
            and AutoDiffXd alike). The force prediction the supervisor checks the reading
            against and the rest state it restarts from are the running design's: the
            nominal's would read another plant's estimate."""
            if not self._switching:
                return self.parameters
            return self._parameters_for(self._tissue_of(state))

        def _parameters_for(self, tissue: tuple[float, float, float]) -> np.ndarray:
            # The parameters in use, kept while the tissue holds (every sample between
            # re-designs): a comparison, cheaper than a cache lookup.
            if tissue != self._tissue_in_use:
                self._tissue_in_use = tissue
                self._parameters_in_use = self._cached_parameters(tissue)
            return self._parameters_in_use

        def _calc_control(self, context, output):
            output.SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(self._n))

        def _calc_state_estimate(self, context, output):
            state = context.get_discrete_state_vector().CopyToVector()
            output.SetFromVector(state[: self.design.plant.discrete.num_states])

        def control(self, state):
            """The control ``u`` that ``state`` holds, m/s^2."""
            return state[self._n]

        def force_prediction(self, state):
            """The force the model expects at the next sample of ``state``, N
            (:func:`~drake_aob.kernels.aob.force_prediction`)."""
            if T is float:
                return kernel.force_prediction(self.parameters_of(state), state)
            return python_source(kernel.force_prediction)(self.parameters, state)

        def active_state(self, state):
            """``H_d d_hat`` of ``state``, m/s^2."""
            if T is float:
                return kernel.active_state(self.parameters_of(state), state)
            return python_source(kernel.active_state)(self.parameters, state)

        def _calc_force_prediction(self, context, output):
            state = context.get_discrete_state_vector().CopyToVector()
            output.SetAtIndex(0, self.force_prediction(state))

        def _calc_active_state(self, context, output):
            state = context.get_discrete_state_vector().CopyToVector()
            output.SetAtIndex(0, self.active_state(state))

    return Impl


AobForceController = AobForceController_[None]
