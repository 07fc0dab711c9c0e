"""Parameters: paper defaults, YAML loading with the C++ names, one clear error per invalid field."""

import math

import mpic
import numpy as np
import pytest


def test_defaults_are_the_paper_experiment():
    p = mpic.MpicParameters()
    assert p.impedance.Ts == 0.002 and p.Np == 10
    np.testing.assert_array_equal(p.impedance.M, [5, 5, 5])
    np.testing.assert_array_equal(p.impedance.D, [100, 100, 31.6])
    np.testing.assert_array_equal(p.impedance.K, [500, 500, 50])
    assert p.solver.backend == mpic.QpBackend.qpoases


def test_yaml_round_trip(tmp_path):
    (tmp_path / "p.yaml").write_text(
        """
Np: 12
impedance: {M: [4, 4, 4], D: [70.7, 70.7, 31.6], K: [250, 250, 50], Ts: 0.01, discretization: forward_euler}
constraints:
  position_upper: [0.05, .inf, .inf]
  velocity_upper: [0.005, inf, inf]
  halfspaces: [{n: [1, 1, 0], d: 0.02}]
solver: {backend: eiquadprog, soft_constraints: false}
"""
    )
    p = mpic.load_parameters(tmp_path / "p.yaml")
    assert p.Np == 12 and p.impedance.Ts == 0.01
    assert p.impedance.discretization == mpic.Discretization.forward_euler
    assert p.solver.backend == mpic.QpBackend.eiquadprog and not p.solver.soft_constraints
    assert p.constraints.position_upper[0] == 0.05 and math.isinf(p.constraints.velocity_upper[1])
    assert len(p.constraints.halfspaces) == 1 and p.constraints.halfspaces[0].d == 0.02
    again = mpic.parameters_from_dict(mpic.parameters_to_dict(p))
    assert mpic.parameters_to_dict(again) == mpic.parameters_to_dict(p)
    mpic.Mpic(p)


INVALID = [
    ({"impedance": {"M": [0, 5, 5]}}, r"impedance\.M\[0\] = 0: must be finite and > 0"),
    ({"impedance": {"D": [1, -2, 1]}}, r"impedance\.D\[1\] = -2"),
    ({"impedance": {"K": [1, 1, -50]}}, r"impedance\.K\[2\] = -50"),
    ({"impedance": {"Ts": 0}}, r"impedance\.Ts = 0: must be finite and > 0"),
    ({"impedance": {"Ts": -0.01}}, r"impedance\.Ts = -0\.01"),
    ({"Np": 0}, r"Np = 0: must be >= 1"),
    ({"R": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}, r"R = -1: must be positive definite"),
    ({"constraints": {"position_lower": [0.2, 0, 0], "position_upper": [0.1, 1, 1]}},
     r"constraints\.position_lower\[0\] = 0\.2: must be <= constraints\.position_upper\[0\]"),
    ({"constraints": {"velocity_lower": [0, 0, 1], "velocity_upper": [1, 1, 0]}},
     r"constraints\.velocity_lower\[2\] = 1"),
    ({"constraints": {"halfspaces": [{"n": [0, 0, 0], "d": 0.1}]}}, r"constraints\.halfspaces\[0\]\.n"),
    ({"solver": {"max_iterations": 0}}, r"solver\.max_iterations = 0: must be >= 1"),
    ({"solver": {"soft_penalty": -1}}, r"solver\.soft_penalty = -1"),
    ({"solver": {"backend": "gurobi"}}, r"solver\.backend = 'gurobi': must be one of qpoases, eiquadprog, proxqp"),
    ({"impedance": {"discretization": "rk4"}}, r"impedance\.discretization = 'rk4': must be one of zoh"),
    ({"impedance": {"stiffness": [1, 1, 1]}}, r"impedance\.stiffness: unknown field; allowed: D, K, M, Ts"),
    ({"Np": 2.5}, r"Np = 2\.5: must be an integer"),
    ({"impedance": {"M": [1, 2]}}, r"impedance\.M = \[1, 2\]: must be a list of 3 numbers"),
]


@pytest.mark.parametrize("data,message", INVALID, ids=[m.split(" ")[0].replace("\\", "") for _, m in INVALID])
def test_invalid_parameter_is_a_clear_error(data, message):
    with pytest.raises(mpic.MpicError, match=message):
        mpic.parameters_from_dict(data)


def test_error_is_a_value_error():
    p = mpic.MpicParameters()
    p.impedance.M = [-1, 1, 1]
    with pytest.raises(ValueError, match=r"impedance\.M\[0\] = -1"):
        mpic.Mpic(p)
