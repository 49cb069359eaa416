"""Scenarios: the data that defines a closed-loop experiment, loadable from YAML.

A :class:`Scenario` is plain data: the sections of :mod:`drake_aob.scenarios.sections`, read
with ``pydrake.common.yaml.yaml_load_typed`` (a variant by its tag, ``motion: !Breathing``);
:mod:`drake_aob.scenarios.models` turns one into models and
:func:`drake_aob.scenarios.stations.build_closed_loop` into a Drake Diagram. The three presets
follow the paper (Section 5, read as docs/paper-reading.md says):

* ``static``: in-vitro tissue alpha 34.3 N s/m, beta 200 N/m, gamma 0.024 s; AOB with R 0.01,
  Qx 1e-9, Qp 1e-5; triple pole at s = -10 (rise 213 ms); desired 2 N; beta estimated on-line.
* ``breathing``: PVC phantom alpha 5.0, beta 290, gamma 0.02; Qx 1e-11, Qp 1e-6, R 1e-2; 0.080 s
  rise time; desired 2 N; 0.2 Hz, 5 mm sinusoid.
* ``heart``: the same phantom and design under the synthetic beating heart of
  :class:`drake_aob.motion.HeartMotion`.

A YAML file overrides any field of a preset (``drake-aob simulate breathing --scenario f.yaml``);
a section of a variant without a tag overrides the preset's variant, a tag replaces it::

    duration: 30.0
    sensor: {noise_std: 0.0}
    tissue: {parameters: {alpha: 5.0, beta: 350.0, gamma: 0.02}}
    motion: !Breathing {amplitude: 0.004}

Files in the spelling before the typed variants (``motion: {kind: breathing}``) still load
(:mod:`drake_aob.scenarios.legacy`), with a ``FutureWarning`` that says what to write.
"""

import copy
import dataclasses
import math
import types
import typing
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import yaml  # pydrake's YAML reader is PyYAML underneath: its syntax errors are yaml.YAMLError
from pydrake.common.yaml import yaml_load_data, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from drake_aob.errors import InvalidDataError, InvalidParameterError, did_you_mean
from drake_aob.faults import parse_fault
from drake_aob.motion import (
    MOTION_ENDS,
    check_motion_axes,
    check_recorded_axes,
    implausible_motion,
)
from drake_aob.recordings import recording_or_file, recording_path
from drake_aob.robots import arm_model
from drake_aob.scenarios import legacy
from drake_aob.scenarios.controllers import CONTROLLERS, PAPER_AOBS, apply_controller
from drake_aob.scenarios.sections import (
    ADAPTED_PARAMETERS,
    ESTIMATED_PARAMETERS,
    IMPLEMENTATIONS,
    Aob,
    ArmConfig,
    Breathing,
    ControllerConfig,
    EstimatorConfig,
    Heart,
    Motion,
    Off,
    PeriodicAob,
    RealisticHeart,
    Recorded,
    SafetyConfig,
    SensorConfig,
    Static,
    SurfaceConfig,
    TissueConfig,
    _kb,
)
from drake_aob.tissue.models import KelvinBoltzmann, model_class
from drake_aob.tissue.plausibility import require_plausible_tissue
from drake_aob.tissue.surfaces import require_plausible_radius, unit_vector

#: The scenario presets, by name.
PRESETS = ("static", "breathing", "heart")


def _default_simulator() -> SimulatorConfig:
    # Fixed-step RK3 at the control period: the torque is piecewise constant on it, and the
    # fastest continuous dynamics (tissue lag gamma >= 20 ms) are 20x slower.
    return SimulatorConfig(
        integration_scheme="runge_kutta3", max_step_size=1e-3, use_error_control=False
    )


@dataclass(slots=True)
class Scenario:
    """A closed-loop experiment.

    Attributes:
        name: label for reports.
        duration: simulated time, s.
        seed: sensor-noise seed.
        sample_period: control period T, s.
        metrics_start: start of the window in which force errors are measured, s (the initial
            approach to the desired force lies before it).
        tissue, surface, motion, controller, estimator, sensor, arm, safety: see their
            classes (:mod:`drake_aob.scenarios.sections`); ``motion`` is one of
            :data:`~drake_aob.scenarios.sections.Motion`.
        faults: injected faults, each ``NAME[:key=value,...]`` (:mod:`drake_aob.faults`).
        simulator: Drake's integrator settings.
        implementation: ``"compiled"`` (default): Drake's C++ systems carry the parts whose
            math allows it (the contact of a homogeneous, non-fractional tissue, the
            surface motion, the sensor noise), from the same models, and one compiled system
            the controller station where it runs the controller (a supervised AOB, periodic
            or not, with or without the feed-forward and the beta estimator, on the default
            surface:
            :mod:`drake_aob.systems.compiled_controller`); ``"python"``: every part is its
            readable Python LeafSystem, the controller station composed of its systems (the
            reference the compiled parts are tested against).
    """

    name: str = "custom"
    duration: float = 20.0
    seed: int = 0
    sample_period: float = 1e-3
    metrics_start: float = 5.0
    tissue: TissueConfig = field(default_factory=TissueConfig)
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    motion: Motion = field(default_factory=Static)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    arm: ArmConfig = field(default_factory=ArmConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    faults: list[str] = field(default_factory=list)
    simulator: SimulatorConfig = field(default_factory=_default_simulator)
    implementation: str = "compiled"


def preset(name: str) -> Scenario:
    """The ``static``, ``breathing`` or ``heart`` scenario of the paper's Section 5."""
    if name == "static":
        static_tissue = _kb(34.3, 200.0, 0.024)
        return Scenario(
            name="static",
            duration=10.0,
            metrics_start=3.0,
            tissue=TissueConfig(parameters=dict(static_tissue)),
            motion=Static(),
            controller=ControllerConfig(
                law=PAPER_AOBS["static"](), design_tissue=dict(static_tissue)
            ),
            estimator=EstimatorConfig(enabled=True),
        )
    if name == "breathing":
        return Scenario(name="breathing", motion=Breathing())
    if name == "heart":
        return Scenario(name="heart", motion=Heart())
    raise InvalidParameterError("scenario", name, f"one of {', '.join(PRESETS)}")


#: Physiological rates (Hz) a scenario or flag may give: the slowest ventilation to the fastest
#: heartbeat (300 bpm), with room on both sides.
RATE_RANGE_HZ = (0.02, 5.0)


def require_plausible_rate(field: str, value: float) -> float:
    """Return ``value`` (Hz) if it is in :data:`RATE_RANGE_HZ`; else raise, naming the likely
    mistake when it is one (beats or breaths per minute given as Hz)."""
    low, high = RATE_RANGE_HZ
    if not (isinstance(value, int | float) and low <= value <= high):
        hint = ""
        if isinstance(value, int | float) and low <= value / 60.0 <= high:
            hint = f" (is it per minute? {value:g}/min is {value / 60.0:.4g} Hz)"
        raise InvalidParameterError(field, value, f"in [{low:g}, {high:g}] Hz{hint}")
    return value


def _tags(union: object) -> str:
    return ", ".join(legacy.tag(cls) for cls in typing.get_args(union))


def validate_scenario(scenario: Scenario, source: str = "scenario") -> Scenario:
    """Check the scenario as a whole before anything is built (each error names its field).

    What needs the models (a tissue's parameters, a design's feasibility) is checked where they
    are built; this catches, in no time, what would otherwise fail after a long simulation.
    """

    def refuse(field: str, value: object, allowed: str) -> None:
        where = "" if source == "scenario" else f" (in {source})"
        raise InvalidParameterError(field, value, allowed + where)

    def positive(field: str, value: float, unit: str) -> None:
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
            refuse(field, value, f"> 0 {unit}")

    positive("duration", scenario.duration, "s")
    positive("sample_period", scenario.sample_period, "s")
    if not 0.0 <= scenario.metrics_start < scenario.duration:
        refuse(
            "metrics_start",
            scenario.metrics_start,
            f">= 0 s and < the duration, {scenario.duration:g} s",
        )
    if scenario.sample_period > 0.01:
        refuse("sample_period", scenario.sample_period, "<= 0.01 s")
    _validate_variants(scenario, refuse)
    controller = scenario.controller
    positive("controller.desired_force", controller.desired_force, "N")
    if not (math.isfinite(scenario.sensor.noise_std) and scenario.sensor.noise_std >= 0.0):
        refuse("sensor.noise_std", scenario.sensor.noise_std, ">= 0 N")
    if scenario.estimator.enabled and not isinstance(controller.law, Aob | PeriodicAob | Off):
        refuse(
            "estimator.enabled",
            True,
            f"false for controller.law !{type(controller.law).__name__} (only the KB-model "
            "AOBs re-design for a stiffness estimate)",
        )
    # The tissue models check their own parameters; here their errors name the section.
    try:
        tissue_class = model_class(scenario.tissue.model)
    except InvalidParameterError as error:
        refuse("tissue.model", scenario.tissue.model, error.allowed)
    for section, cls, parameters in (
        ("tissue.parameters", tissue_class, scenario.tissue.parameters),
        ("controller.design_tissue", KelvinBoltzmann, controller.design_tissue),
    ):
        try:
            model = cls.from_parameters(dict(parameters))
        except InvalidParameterError as error:
            refuse(f"{section}.{error.field}", error.value, error.allowed)
        except TypeError:
            refuse(
                section, sorted(parameters), f"the parameters of {cls.name}: {', '.join(cls.units)}"
            )
        try:
            require_plausible_tissue(model, section)
        except InvalidParameterError as error:
            refuse(error.field, error.value, error.allowed)
    _validate_motion(scenario, refuse)
    _validate_surface(scenario, refuse)
    for text in scenario.faults:
        fault = parse_fault(text)
        if fault.kind == "arrhythmia" and not isinstance(scenario.motion, Heart):
            refuse("faults", text, "an arrhythmia only on the synthetic heart motion")
        if fault.start >= scenario.duration:
            refuse("faults", text, f"a start before the end of the run, {scenario.duration:g} s")
    if scenario.estimator.parameters not in ESTIMATED_PARAMETERS:
        refuse(
            "estimator.parameters", scenario.estimator.parameters, f"one of {ESTIMATED_PARAMETERS}"
        )
    estimator = scenario.estimator
    if estimator.enabled and estimator.adapt:
        if estimator.parameters != "all":
            refuse("estimator.adapt", True, "used with estimator.parameters: all")
        if not isinstance(controller.law, Aob | PeriodicAob):
            refuse(
                "estimator.adapt",
                True,
                f"false for controller.law !{type(controller.law).__name__} (the adaptation "
                "re-makes an AOB)",
            )
        positive("estimator.adapt_period", estimator.adapt_period, "s")
        if not (math.isfinite(estimator.adapt_tolerance) and estimator.adapt_tolerance >= 1.0):
            refuse("estimator.adapt_tolerance", estimator.adapt_tolerance, "a finite factor >= 1")
        if estimator.adapt_gate:
            positive(
                "estimator.adapt_max_normalised_innovation",
                estimator.adapt_max_normalised_innovation,
                "",
            )
            if estimator.adapt_tolerance == 1.0:
                refuse(
                    "estimator.adapt_tolerance",
                    1.0,
                    "a factor > 1 with estimator.adapt_gate (the gate's convergence bound is "
                    "ln(adapt_tolerance) / 3)",
                )
        if estimator.adapt_parameters not in ADAPTED_PARAMETERS:
            refuse(
                "estimator.adapt_parameters",
                estimator.adapt_parameters,
                f"one of {tuple(ADAPTED_PARAMETERS)}",
            )
    if scenario.implementation not in IMPLEMENTATIONS:
        refuse("implementation", scenario.implementation, f"one of {IMPLEMENTATIONS}")
    safety = scenario.safety
    for name in ("force_limit", "force_rate_limit", "innovation_limit", "retract_speed"):
        positive(f"safety.{name}", getattr(safety, name), "")
    positive("safety.approach_speed", safety.approach_speed, "m/s")
    # The arm last: a model that does not load or reach the contact point is refused before
    # any simulation (drake_aob.systems.arm imports this module's neighbours, not this one).
    from drake_aob.systems.arm import check_arm

    try:
        model = arm_model(scenario.arm.model, scenario.arm.tool_frame)
    except InvalidParameterError as error:
        refuse("arm.model", scenario.arm.model, error.allowed)
    tip_x, tip_y = scenario.arm.tip_xy
    check_arm(model, [tip_x, tip_y, scenario.tissue.surface_height])
    return scenario


def _validate_variants(scenario: Scenario, refuse) -> None:
    """Each variant is one of its section's types (a scenario set in Python may hold any)."""
    fields = typing.get_type_hints(type(scenario))
    controller_fields = typing.get_type_hints(ControllerConfig)
    surface_fields = typing.get_type_hints(SurfaceConfig)
    for name, value, union in (
        ("motion", scenario.motion, fields["motion"]),
        ("controller.law", scenario.controller.law, controller_fields["law"]),
        ("controller.rates", scenario.controller.rates, controller_fields["rates"]),
        ("surface.shape", scenario.surface.shape, surface_fields["shape"]),
        ("surface.motion_x", scenario.surface.motion_x, surface_fields["motion_x"]),
        ("surface.motion_y", scenario.surface.motion_y, surface_fields["motion_y"]),
    ):
        if not isinstance(value, typing.get_args(union)):
            named = name == "controller.law" and value in CONTROLLERS
            hint = (
                f" (named controllers such as {value} are set with "
                "drake_aob.scenarios.controllers.apply_controller)"
                if named
                else ""
            )
            refuse(name, value, f"one of {_tags(union)}{hint}")


def _validate_motion(scenario: Scenario, refuse) -> None:
    """The motion's amplitudes and rates, a recording's file, the rate sources' rates."""
    motion = scenario.motion
    amplitudes = {}
    if isinstance(motion, Breathing):
        amplitudes = {"motion.amplitude": [motion.amplitude]}
    elif isinstance(motion, Heart):
        amplitudes = {
            "motion.respiration_amplitudes": motion.respiration_amplitudes,
            "motion.heart_amplitudes": motion.heart_amplitudes,
        }
    for name, values in amplitudes.items():
        span = 2.0 * sum(abs(value) for value in values)
        problem = implausible_motion(span)
        if problem is not None:
            value = values[0] if name == "motion.amplitude" else values
            refuse(name, value, f"in m; {span:g} m peak to peak is {problem}")
    rates = []
    if isinstance(motion, Breathing):
        rates = [("motion.frequency", motion.frequency)]
    elif isinstance(motion, Heart | RealisticHeart):
        rates = [
            ("motion.respiration_rate", motion.respiration_rate),
            ("motion.heart_rate", motion.heart_rate),
        ]
    source = scenario.controller.rates
    rates += [
        (f"controller.rates.{name}", getattr(source, name))
        for name in ("heart_rate", "respiration_rate")
        if getattr(source, name, 0.0) != 0.0  # 0: the rate comes from the motion
    ]
    for name, value in rates:
        try:
            require_plausible_rate(name, value)
        except InvalidParameterError as error:
            refuse(name, value, error.allowed)
    if isinstance(motion, Recorded):
        if not motion.file:
            refuse("motion.file", "", "a CSV file path")
        if not recording_path(motion.file).exists():
            refuse("motion.file", motion.file, recording_or_file(motion.file))
        if motion.end not in MOTION_ENDS:
            refuse("motion.end", motion.end, f"one of {', '.join(MOTION_ENDS)}")


def _validate_surface(scenario: Scenario, refuse) -> None:
    """The surface's geometry and 3-D motion (each error names its field)."""
    surface, motion = scenario.surface, scenario.motion
    radius = getattr(surface.shape, "radius", None)
    if radius is not None:
        try:
            require_plausible_radius("surface.shape.radius", radius)
        except InvalidParameterError as error:
            refuse("surface.shape.radius", radius, error.allowed)
    if surface.friction is not None and not (
        math.isfinite(surface.friction) and surface.friction >= 0.0
    ):
        refuse("surface.friction", surface.friction, ">= 0 (a Coulomb coefficient)")
    unit_vector("surface.normal", surface.normal)
    tilt = surface.tilt
    if not (math.isfinite(tilt.amplitude_deg) and 0.0 <= tilt.amplitude_deg <= 45.0):
        refuse("surface.tilt.amplitude_deg", tilt.amplitude_deg, "in [0, 45] degrees")
    if tilt.amplitude_deg and not (math.isfinite(tilt.frequency) and tilt.frequency > 0.0):
        refuse("surface.tilt.frequency", tilt.frequency, "> 0 Hz")
    if tilt.amplitude_deg:
        unit_vector("surface.tilt.axis", tilt.axis)
    if isinstance(motion, Recorded):
        check_motion_axes(motion.axes)
        if "z" not in motion.axes:
            refuse(
                "motion.axes", motion.axes, "axes that include z (the motion along the force axis)"
            )
        if motion.axes != "z" and recording_path(motion.file).exists():
            # Read the header now: a missing column must stop the run before any simulation.
            check_recorded_axes(motion.file, motion.axes)
    for axis in ("x", "y"):
        lateral = getattr(surface, f"motion_{axis}")
        if not isinstance(lateral, Static) and axis in getattr(motion, "axes", "z"):
            refuse(
                f"surface.motion_{axis}",
                legacy.tag(type(lateral)),
                f"!Static when motion.axes ({motion.axes}) plays the recording's {axis}",
            )


def load_scenario(path: str | Path, defaults: Scenario | None = None) -> Scenario:
    """Read a YAML scenario; fields it leaves out come from ``defaults`` (a preset).

    Maps (tissue parameters) replace the default map rather than merge into it, so that a file
    may switch the tissue model. A variant's section with a tag is that variant (its fields
    from the file, the others its defaults); without a tag it overrides the defaults' variant.
    The old spelling (``controller.kind``, ``motion.kind``, ...) is read through
    :mod:`drake_aob.scenarios.legacy`, with a ``FutureWarning`` naming what to write;
    ``controller.kind`` may there name any controller of
    :data:`drake_aob.scenarios.controllers.CONTROLLERS` (``aob_tuned``, ``aob_feedforward``:
    applied first, on the file's motion, the file's own controller fields over them).

    Raises:
        InvalidDataError: A file that cannot be read, is not YAML, or does not fit the scenario's
            sections; the message names the file and the field
            (``tissue.modle: unknown field; did you mean model?``).
    """
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise InvalidDataError(source, f"cannot be read ({error.strerror})") from None
    try:
        document = yaml_load_data(text)
    except yaml.YAMLError as error:
        # Not YAML at all (an unclosed bracket, a tab): say where, in one line.
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise InvalidDataError(source, f"{where}is not valid YAML ({problem})") from None
    if document is None:
        raise InvalidDataError(
            source, "is empty (a scenario file maps sections to the fields it overrides)"
        )
    defaults = copy.deepcopy(defaults or Scenario())
    notes: list[str] = []
    controller = document.get("controller") if isinstance(document, dict) else None
    named = controller.get("kind") if isinstance(controller, dict) else None
    if not isinstance(named, str | None):
        named = None  # not a name: the schema check says what is wrong
    if named is not None and named not in legacy.LAWS:
        if named not in CONTROLLERS:
            raise InvalidDataError(
                source,
                f"controller.kind: {named!r} is not a controller"
                f"{did_you_mean(named, CONTROLLERS)} (one of {', '.join(CONTROLLERS)})",
            )
        # A named controller's settings depend on the motion: the file's motion first.
        document = copy.deepcopy(document)
        del document["controller"]["kind"]
        if "motion" in document:
            defaults.motion = _typed({"motion": document["motion"]}, defaults, source, []).motion
        apply_controller(defaults, named)
        notes.append(
            f"{source}: controller.kind: {named} is the old spelling of a named controller; "
            f"pass --controller {named} (or set controller.law)"
        )
    scenario = _typed(document, defaults, source, notes)
    for note in notes:
        warnings.warn(note, FutureWarning, stacklevel=2)
    return scenario


def _typed(document: dict, defaults: Scenario, source: str, notes: list[str]) -> Scenario:
    """``document`` (parsed YAML) over ``defaults``: upgraded from the old spelling, checked
    against the sections' types, loaded."""
    try:
        if isinstance(document, dict):
            document, upgraded, dropped = legacy.upgrade(document, defaults, source)
            notes += upgraded
            # A field left out had no effect, but a malformed one is still refused.
            for where, value, owner in dropped:
                _check_section(value, owner, where)
        _check_section(document, Scenario, "")
    except _SchemaError as error:
        raise InvalidDataError(source, str(error)) from None
    try:
        return yaml_load_typed(
            schema=Scenario,
            data=_dump_plain(document),
            defaults=copy.deepcopy(defaults),
            retain_map_defaults=False,
        )
    except (AssertionError, AttributeError, KeyError, RuntimeError, TypeError, ValueError) as error:
        # _check_section let it pass: one line of pydrake's message rather than a traceback.
        message = " ".join(str(error).split()) or type(error).__name__
        raise InvalidDataError(source, f"is not a valid scenario: {message[:200]}") from None


class _SchemaError(Exception):
    """A YAML value that does not fit its field (the message names the field)."""


def _fields(schema: type) -> dict[str, object]:
    """Field name -> type of a section: a dataclass here, or one of pydrake's bound settings
    (``SimulatorConfig``), which list theirs in ``__fields__``."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {item.name: hints[item.name] for item in dataclasses.fields(schema)}
    return {item.name: item.type for item in schema.__fields__}


def _check_section(value: object, schema: type, where: str) -> None:
    """Raise :class:`_SchemaError` unless ``value`` (parsed YAML) fits the section ``schema``
    as pydrake's typed loader reads it, naming the first field that does not."""
    name = where or "a scenario"
    fields = _fields(schema)
    if not isinstance(value, dict):
        example = f"e.g. {next(iter(fields))}: ..." if fields else "{}"
        raise _SchemaError(
            f"{where + ': ' if where else ''}{value!r} is not a section ({name} maps its fields "
            f"to values, {example})"
        )
    for key, item in value.items():
        if key == "_tag":
            continue
        path = f"{where}.{key}" if where else str(key)
        if key not in fields:
            known = ", ".join(fields) or "no fields"
            hint = did_you_mean(key, fields) or f" ({name} has {known})"
            raise _SchemaError(f"{path}: unknown field{hint}")
        _check_value(item, fields[key], path)


def _check_value(value: object, annotation: object, where: str) -> None:
    origin, arguments = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in arguments:
            return
        members = [argument for argument in arguments if argument is not type(None)]
        if len(members) > 1:
            _check_variant(value, members, where)
            return
        (annotation,) = members
        origin, arguments = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is list:
        if not isinstance(value, list):
            raise _SchemaError(f"{where}: {value!r} is not a list ([a, b, ...])")
        for index, item in enumerate(value):
            _check_value(item, arguments[0], f"{where}[{index}]")
    elif origin is dict:
        if not isinstance(value, dict):
            raise _SchemaError(f"{where}: {value!r} is not a mapping ({{name: value, ...}})")
        for key, item in value.items():
            _check_value(item, arguments[1], f"{where}.{key}")
    elif isinstance(annotation, type) and annotation in (float, int):
        _check_number(value, annotation, where)
    elif annotation is bool:
        if not isinstance(value, bool) and value not in ("true", "false"):
            raise _SchemaError(f"{where}: {value!r} is not true or false")
    elif annotation is str:
        if not isinstance(value, str):
            raise _SchemaError(f"{where}: {value!r} is not text (quote it: '{value}')")
    else:
        _check_section(value, annotation, where)


def _check_variant(value: object, members: list[type], where: str) -> None:
    """A typed variant: a tagged section of one of ``members``."""
    tags = {legacy.tag(member): member for member in members}
    if not isinstance(value, dict):
        raise _SchemaError(
            f"{where}: {value!r} is not a section (one of {', '.join(tags)} {{...}})"
        )
    chosen = tags.get(value.get("_tag"))
    if chosen is None:
        hint = did_you_mean(value.get("_tag"), tags)
        raise _SchemaError(f"{where}: {value.get('_tag')} is not one of {', '.join(tags)}{hint}")
    _check_section(value, chosen, where)


def _check_number(value: object, annotation: type, where: str) -> None:
    kind = "a number" if annotation is float else "an integer"
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise _SchemaError(f"{where}: {value!r} is not {kind}")
    if isinstance(value, float) and annotation is int and not value.is_integer():
        raise _SchemaError(f"{where}: {value!r} is not {kind}")
    if isinstance(value, str):
        try:
            annotation(value)
        except ValueError:
            # "0.02 N": a number with its unit. Say how to write it.
            leading = value.split()[0] if value.split() else ""
            try:
                hint = f"; write {annotation(leading)!r}: every value is in SI units (N, m, s, Hz)"
            except ValueError:
                hint = ""
            raise _SchemaError(f"{where}: {value!r} is not {kind}{hint}") from None


class _TaggedDumper(yaml.SafeDumper):
    """Writes a mapping with a ``_tag`` item as a tagged mapping (pydrake reads it back), in
    Drake's layout: a mapping on one line only when empty, a list of scalars on one line."""

    def serialize_node(self, node, parent, index):
        if isinstance(node, yaml.MappingNode):
            node.flow_style = len(node.value) == 0
        return super().serialize_node(node, parent, index)


_TaggedDumper.add_representer(
    dict,
    lambda dumper, data: (
        dumper.represent_mapping(data["_tag"], {k: v for k, v in data.items() if k != "_tag"})
        if "_tag" in data
        else dumper.represent_dict(data)
    ),
)


def _dump_plain(plain: dict) -> str:
    return yaml.dump(plain, Dumper=_TaggedDumper, sort_keys=False, default_flow_style=None)


def _plain(value: object, annotation: object) -> object:
    """``value`` of type ``annotation`` as parsed YAML: every variant tagged, every unset
    optional field an explicit null (so that the text reads back alone or over a preset)."""
    origin, arguments = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        members = [argument for argument in arguments if argument is not type(None)]
        (member,) = [m for m in members if isinstance(value, m)] if len(members) > 1 else members
        plain = _plain(value, member)
        return {"_tag": legacy.tag(member), **plain} if len(members) > 1 else plain
    if origin is list:
        return [_plain(item, arguments[0]) for item in value]
    if origin is dict:
        return {key: _plain(item, arguments[1]) for key, item in value.items()}
    if annotation in (float, int, bool, str):
        return annotation(value)
    return {name: _plain(getattr(value, name), item) for name, item in _fields(annotation).items()}


def dump_scenario(scenario: Scenario) -> str:
    """The YAML text of ``scenario``: every section, every variant tagged."""
    return _dump_plain(_plain(scenario, Scenario))


def scenario_from_text(text: str) -> Scenario:
    """The scenario of a YAML text that :func:`dump_scenario` wrote (complete: no defaults
    needed). Scenarios cross process boundaries this way: pydrake's settings do not pickle."""
    return yaml_load_typed(schema=Scenario, data=text, retain_map_defaults=False)
