"""One flat-out envelope (issue 21): the station-to-station runs and optimal driving's flat-out
run drive the same :func:`aalrt.driving.speed_envelope`, differing only in the named margins."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import aalrt
from aalrt.driving import flat_out, speed_envelope

LINE = Path(__file__).resolve().parents[2] / "data" / "lines" / "example_ttobench.json"


@pytest.fixture(scope="module")
def run():
    return aalrt.Line.from_file(LINE).segment("Market", "Ridge")


def test_flat_out_drives_the_envelope_at_the_limits(run):
    veh = aalrt.Vehicle.aalrt()
    fo = flat_out(veh, run, ds=1.0)
    env = speed_envelope(veh, run, cell_m=1.0, min_accel=0.0, brake_margin=1.0)
    v = np.r_[fo.steps.v_start.to_numpy(), fo.steps.v_end.to_numpy()[-1]]
    assert np.array_equal(v, env.v.to_numpy())


def test_the_service_margin_and_the_climb_hold_only_slow_the_run(run):
    """simulate_run's approach (brake margin 1.02, hold below 0.05 m/s^2) is nowhere faster
    than the envelope at the limits, and the margin alone lengthens every braking."""
    veh = aalrt.Vehicle.aalrt()
    limits = speed_envelope(veh, run, min_accel=0.0, brake_margin=1.0).v.to_numpy()
    service = speed_envelope(veh, run).v.to_numpy()
    assert np.all(service <= limits + 1e-12)
    assert service.sum() < limits.sum()


def test_boundary_speeds(run):
    veh = aalrt.Vehicle.aalrt()
    env = speed_envelope(veh, run, v_start=5.0, v_end=3.0)
    assert env.v.iloc[0] == 5.0 and env.v.iloc[-1] == 3.0
    assert np.all(env.v.to_numpy() >= speed_envelope(veh, run).v.to_numpy() - 1e-12)
    with pytest.raises(ValueError, match=r"v_end must lie in \[0, .*got -1"):
        speed_envelope(veh, run, v_end=-1.0)
    with pytest.raises(ValueError, match=r"v_start must lie in \[0, .*got 99"):
        speed_envelope(veh, run, v_start=99.0)
    short = aalrt.Segment("A", "B", 50.0, 0.0, 0, "forward")
    with pytest.raises(ValueError, match=r"v_start=15 m/s is too fast for run A -> B"):
        speed_envelope(veh, short, v_start=15.0)
    with pytest.raises(ValueError, match=r"v_end=15 m/s cannot be reached on run A -> B"):
        speed_envelope(veh, short, v_end=15.0)
    with pytest.raises(ValueError, match="brake_margin must be >= 1"):
        speed_envelope(veh, run, brake_margin=0.5)
