"""Parameters: paper defaults, YAML loading with the C++ names, one clear error per invalid field."""

import math

import mpic
import numpy as np
import pytest


def test_defaults_are_the_paper_experiment():
    p = mpic.MpicParameters()
    assert mpic.ControllerParameters().period == mpic.DEFAULT_PERIOD == 0.002 and p.Np == 10
    np.testing.assert_array_equal(p.impedance.M, [5, 5, 5])
    np.testing.assert_array_equal(p.impedance.D, [100, 100, 31.6])
    np.testing.assert_array_equal(p.impedance.K, [500, 500, 50])
    assert p.solver.backend == mpic.QpBackend.dual  # the project's own solver (BENCHMARKS.md)


def test_yaml_round_trip(tmp_path):
    (tmp_path / "p.yaml").write_text(
        """
Np: 12
impedance: {M: [4, 4, 4], D: [70.7, 70.7, 31.6], K: [250, 250, 50], discretization: forward_euler}
constraints:
  position_upper: [0.05, .inf, .inf]
  velocity_upper: [0.005, inf, inf]
  halfspaces: [{n: [1, 1, 0], d: 0.02}]
solver: {backend: eiquadprog, soft_constraints: false}
"""
    )
    p = mpic.load_parameters(tmp_path / "p.yaml")
    assert p.Np == 12
    assert p.impedance.discretization == mpic.Discretization.forward_euler
    assert p.solver.backend == mpic.QpBackend.eiquadprog and not p.solver.soft_constraints
    assert p.constraints.position_upper[0] == 0.05 and math.isinf(p.constraints.velocity_upper[1])
    assert len(p.constraints.halfspaces) == 1 and p.constraints.halfspaces[0].d == 0.02
    again = mpic.parameters_from_dict(mpic.parameters_to_dict(p))
    assert mpic.parameters_to_dict(again) == mpic.parameters_to_dict(p)
    assert again == p  # field-wise equality from the field tables
    assert mpic.Mpic(p, period=0.01).period == 0.01


INVALID = [
    ({"impedance": {"M": [0, 5, 5]}}, r"impedance\.M\[0\] = 0: must be finite and in \[0\.001, 1000000\] \[kg\]"),
    ({"impedance": {"K": [1e7, 5, 5]}}, r"impedance\.K\[0\] = 10000000: must be finite and in \(0, 1000000\]"),
    ({"impedance": {"D": [1, -2, 1]}}, r"impedance\.D\[1\] = -2"),
    ({"impedance": {"K": [1, 1, -50]}}, r"impedance\.K\[2\] = -50"),
    ({"impedance": {"Ts": 0.01}}, r"impedance\.Ts: unknown field; moved to the period argument of Mpic"),
    ({"Np": 0}, r"Np = 0: must be in \[1, 200\]"),
    ({"R": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}, r"R = -1: must be positive definite"),
    ({"constraints": {"position_lower": [0.2, 0, 0], "position_upper": [0.1, 1, 1]}},
     r"constraints\.position_lower\[0\] = 0\.2: must be <= constraints\.position_upper\[0\]"),
    ({"constraints": {"velocity_lower": [0, 0, 1], "velocity_upper": [1, 1, 0]}},
     r"constraints\.velocity_lower\[2\] = 1"),
    ({"constraints": {"halfspaces": [{"n": [0, 0, 0], "d": 0.1}]}}, r"constraints\.halfspaces\[0\]\.n"),
    ({"solver": {"max_iterations": 0}}, r"solver\.max_iterations = 0: must be >= 1"),
    ({"solver": {"soft_penalty": -1}}, r"solver\.soft_penalty = -1"),
    ({"solver": {"backend": "gurobi"}}, r"solver\.backend = 'gurobi': must be one of qpoases, eiquadprog, dual"),
    ({"impedance": {"discretization": "rk4"}}, r"impedance\.discretization = 'rk4': must be one of zoh"),
    ({"impedance": {"stiffness": [1, 1, 1]}}, r"impedance\.stiffness: unknown field; allowed: M, D, K, discretization"),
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


def test_yaml_numbers_as_yaml_1_1_reads_them():
    # YAML 1.1 reads 2e-3 (no dot) as the string "2e-3"; it is a number here.
    p = mpic.controller_parameters_from_dict({"period": "2e-3", "mpic": {"constraints": {"speed_limit": ".inf"}}})
    assert p.period == 0.002 and math.isinf(p.mpic.constraints.speed_limit)


def test_every_field_has_a_unit_doc_and_a_default_that_validates():
    structs = [mpic.ControllerParameters, mpic.MpicParameters, mpic.ImpedanceParameters, mpic.ConstraintParameters,
               mpic.SolverParameters, mpic.AdrcParameters, mpic.ComputedTorqueParameters, mpic.JointMapParameters,
               mpic.OrientationParameters, mpic.WrenchParameters, mpic.SafetyParameters, mpic.HalfSpace]
    for cls in structs:
        for f in cls.FIELDS:
            assert f["doc"], (cls.__name__, f["name"])
            assert f["kind"] in {"bool", "int", "float", "enum", "vector", "matrix", "struct", "list"}
        cls().validate()


def test_setters_take_sequences_and_name_the_field():
    p = mpic.ConstraintParameters()
    p.position_upper = (0.01, math.inf, 1)
    assert p.position_upper[0] == 0.01
    with pytest.raises(mpic.MpicError, match=r"position_upper = \[1, 2\]: must be 3 numbers"):
        p.position_upper = [1, 2]
    assert "position_upper=[0.01, inf, 1]" in repr(p)
