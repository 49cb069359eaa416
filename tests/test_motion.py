"""Surface motions (drake_aob.motion)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_aob.errors import InvalidDataError, InvalidParameterError
from drake_aob.motion import (
    Breathing,
    HeartMotion,
    RateStep,
    RecordedMotion,
    StaticSurface,
    read_motion_csv,
)

TIME = np.arange(0.0, 12.0, 1e-3)


@pytest.mark.parametrize(
    "motion",
    [
        StaticSurface(),
        Breathing(),
        HeartMotion(),
        HeartMotion(variability=0.1),
        HeartMotion(rate_steps=(RateStep(3.0, 1.44), RateStep(7.0, 0.96))),
    ],
)
def test_motions_start_at_zero_and_their_rate_is_the_derivative(motion):
    displacement, rate = motion.sample(TIME)
    assert displacement[0] == pytest.approx(0.0, abs=1e-15)
    numeric = np.gradient(displacement, TIME)
    # Compare away from rate steps, where the velocity legitimately jumps.
    smooth = np.ones(TIME.size, bool)
    for step in getattr(motion, "rate_steps", ()):
        smooth &= np.abs(TIME - step.time) > 0.005
    np.testing.assert_allclose(numeric[1:-1][smooth[1:-1]], rate[1:-1][smooth[1:-1]], atol=2e-5)


def test_breathing_is_the_papers_sinusoid():
    displacement, _ = Breathing().sample(TIME)
    assert np.ptp(displacement) == pytest.approx(0.010, rel=1e-6)
    assert displacement[1250] == pytest.approx(0.005)


def test_synthetic_heart_has_respiration_and_heartbeat_harmonics_up_to_5_hz():
    motion = HeartMotion()
    displacement, _ = motion.sample(np.arange(0.0, 50.0, 1e-3))
    spectrum = np.abs(np.fft.rfft(displacement - displacement.mean()))
    frequencies = np.fft.rfftfreq(displacement.size, 1e-3)
    peaks = {round(frequencies[i], 2) for i in np.argsort(spectrum)[-6:]}
    assert peaks == {0.2, 0.4, 1.2, 2.4, 3.6, 4.8}
    assert motion.max_frequency() == pytest.approx(4.8)
    assert 0.008 < np.ptp(displacement) < 0.011


def test_heart_rate_step_keeps_the_motion_continuous():
    motion = HeartMotion(rate_steps=(RateStep(5.0, 1.44),))
    before, _ = motion.surface_state(5.0 - 1e-9)
    after, _ = motion.surface_state(5.0 + 1e-9)
    assert after == pytest.approx(before, abs=1e-8)
    assert motion.heart_rate_at(4.9) == 1.2 and motion.heart_rate_at(5.1) == 1.44


def test_recorded_motion_interpolates_loops_and_holds(tmp_path):
    time = np.linspace(0.0, 2.0, 201)
    height = 0.003 * np.sin(2 * np.pi * 0.5 * time)
    looped = RecordedMotion(time, height, end="loop")
    # The loop cross-fades over its first 0.2 s (a tenth of the record) from the record at
    # t = 1.8 s, where it starts, so later samples are the record less that first height.
    start = 0.003 * np.sin(np.pi * (2.0 - 0.2))
    assert looped.duration == pytest.approx(1.8)
    assert looped.surface_state(0.505)[0] == pytest.approx(
        0.003 * np.sin(np.pi * 0.505) - start, abs=1e-6
    )
    assert looped.surface_state(looped.duration + 0.3)[0] == pytest.approx(
        looped.surface_state(0.3)[0]
    )
    held = RecordedMotion(time, height, end="hold")
    assert held.surface_state(5.0) == (pytest.approx(height[-1] - height[0]), 0.0)
    path = tmp_path / "motion.csv"
    path.write_text(
        "t,z_mm,comment\n"
        + "\n".join(f"{t},{1e3 * z},x" for t, z in zip(time, height, strict=True))
        + "\n"
    )
    read = read_motion_csv(path)
    assert read.surface_state(0.505)[0] == pytest.approx(looped.surface_state(0.505)[0])


def test_a_looped_recording_has_no_seam():
    # A record whose end is far from its start (a ramp): joined directly, the loop would jump.
    time = np.arange(0.0, 10.0, 0.02)
    height = 0.002 * np.sin(2 * np.pi * 1.3 * time) + 1e-4 * time
    motion = RecordedMotion(time, height, end="loop", lowpass_hz=5.0)
    grid = np.arange(0.0, 2 * motion.duration, 1e-3)
    displacement, rate = motion.sample(grid)
    # The largest step and rate stay those of the 1.3 Hz wave (2 mm: 16 mm/s).
    assert np.max(np.abs(np.diff(displacement))) < 2e-5
    assert np.max(np.abs(rate)) < 0.02
    assert np.max(np.abs(np.gradient(rate, 1e-3))) < 0.3


def test_lowpass_removes_content_above_the_cutoff():
    time = np.arange(0.0, 4.0, 1e-3)
    height = 0.002 * np.sin(2 * np.pi * 1.0 * time) + 0.001 * np.sin(2 * np.pi * 20.0 * time)
    filtered, _ = RecordedMotion(time, height, lowpass_hz=5.0).sample(time[500:3500])
    slow = 0.002 * np.sin(2 * np.pi * 1.0 * time[500:3500])
    # Displacements are relative to the (filtered) first sample: compare about the means.
    assert np.max(np.abs((filtered - filtered.mean()) - (slow - slow.mean()))) < 1e-4


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t,y\n0,1\n", "lacks column"),
        ("t,z\n0,0\n0,1\n1,2\n2,3\n", "line 3: time 0"),
        ("t,z\n0,0\n1,abc\n", "line 3: column 'z' value 'abc' is not a number"),
        ("t,z\n0,0\n1,1\n", "at least 4"),
    ],
)
def test_bad_motion_files(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(InvalidDataError, match=message):
        read_motion_csv(path)


def test_motion_parameters_are_validated():
    with pytest.raises(InvalidParameterError, match="frequency"):
        Breathing(frequency=0.0)
    with pytest.raises(InvalidParameterError, match="rate_steps"):
        HeartMotion(rate_steps=(RateStep(5.0, 1.0), RateStep(2.0, 1.0)))
