"""The Whipple-Carvallo model against the paper (Meijaard et al. 2007) and against bicycleparameters."""

import os

import numpy as np
import pytest

from sbmb.control import riding_model
from sbmb.control.whipple import GEOMETRY_KEYS, canonical_matrices
from sbmb.errors import ConfigError
from sbmb.params import DEFAULT_CONFIG, SCHEMA, load_geometry, load_params

BENCHMARK = os.path.join(os.path.dirname(DEFAULT_CONFIG), "benchmark_bicycle.toml")

# The paper's canonical matrices (section 4, eq. 4.1-4.4 with the Table 1 parameters).
PAPER_M = [[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]]
PAPER_C1 = [[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]]
PAPER_K0 = [[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]]
PAPER_K2 = [[0.0, 76.59734589573222], [0.0, 2.65431523794604]]


@pytest.fixture(scope="module")
def benchmark():
    geometry, g = load_geometry(BENCHMARK)
    return canonical_matrices(geometry, g), g


def test_geometry_section_has_exactly_the_issues_keys():
    assert tuple(SCHEMA["geometry"]) == GEOMETRY_KEYS
    assert len(GEOMETRY_KEYS) == 25


def test_benchmark_canonical_matrices_match_the_paper(benchmark):
    (M, C1, K0, K2), _ = benchmark
    for ours, paper in ((M, PAPER_M), (C1, PAPER_C1), (K0, PAPER_K0), (K2, PAPER_K2)):
        np.testing.assert_allclose(np.array(ours), paper, rtol=1e-12, atol=1e-12)


def test_benchmark_weave_and_capsize_speeds(benchmark):
    matrices, g = benchmark
    assert riding_model.weave_speed_m_s(matrices, g) == pytest.approx(4.29238253634110, abs=1e-9)
    assert riding_model.capsize_speed_m_s(matrices, g) == pytest.approx(6.02426201538837, abs=1e-9)


def test_benchmark_eigenvalues_of_table_2(benchmark):
    matrices, g = benchmark
    at_0 = riding_model.eigenvalues(matrices, 0.0, g)
    np.testing.assert_allclose(at_0.real, [5.53094371765393, 3.13164324790656, -3.13164324790656,
                                           -5.53094371765393], atol=1e-6)
    np.testing.assert_allclose(at_0.imag, 0.0, atol=1e-9)
    at_5 = riding_model.eigenvalues(matrices, 5.0, g)
    expected = [-0.32286642900409, -0.77534188219584 - 4.46486771378823j,
                -0.77534188219584 + 4.46486771378823j, -14.07838969279823]
    np.testing.assert_allclose(at_5, expected, atol=1e-6)


def test_rounded_benchmark_file_moves_the_weave_speed_in_the_fourth_decimal(benchmark):
    """Why the file is built from the paper: bicycleparameters' rounded IHxx, IHzz, IHxz shift it."""
    geometry, g = load_geometry(BENCHMARK)
    rounded = _with(geometry, front_frame_ixx_kg_m2=0.0589, front_frame_izz_kg_m2=0.0071,
                    front_frame_ixz_kg_m2=-0.0076)
    shift = riding_model.weave_speed_m_s(canonical_matrices(rounded, g), g) - 4.29238253634110
    assert 1e-5 < abs(shift) < 1e-3


# A second, different bicycle: the Browser with its rider (Moore's measurements), as bicycleparameters
# ships it in parameter_dicts.meijaard2007_browser_jason.
OURS_FROM_BP = {
    "wheelbase_m": "w", "trail_m": "c", "steer_axis_tilt_rad": "lam",
    "rear_wheel_radius_m": "rR", "rear_wheel_mass_kg": "mR", "rear_wheel_ixx_kg_m2": "IRxx",
    "rear_wheel_iyy_kg_m2": "IRyy", "rear_frame_x_m": "xB", "rear_frame_z_m": "zB",
    "rear_frame_mass_kg": "mB",
    "rear_frame_ixx_kg_m2": "IBxx", "rear_frame_iyy_kg_m2": "IByy", "rear_frame_izz_kg_m2": "IBzz",
    "rear_frame_ixz_kg_m2": "IBxz", "front_frame_x_m": "xH", "front_frame_z_m": "zH",
    "front_frame_mass_kg": "mH", "front_frame_ixx_kg_m2": "IHxx", "front_frame_iyy_kg_m2": "IHyy",
    "front_frame_izz_kg_m2": "IHzz", "front_frame_ixz_kg_m2": "IHxz", "front_wheel_radius_m": "rF",
    "front_wheel_mass_kg": "mF", "front_wheel_ixx_kg_m2": "IFxx", "front_wheel_iyy_kg_m2": "IFyy",
}


def test_browser_bicycle_against_bicycleparameters():
    from bicycleparameters import parameter_dicts
    from bicycleparameters.models import Meijaard2007Model
    from bicycleparameters.parameter_sets import Meijaard2007ParameterSet

    bp = dict(parameter_dicts.meijaard2007_browser_jason)
    geometry = _Geometry({ours: bp[theirs] for ours, theirs in OURS_FROM_BP.items()})
    g = bp["g"]
    model = Meijaard2007Model(Meijaard2007ParameterSet(bp, True))
    ours = canonical_matrices(geometry, g)
    theirs = model.form_reduced_canonical_matrices()
    for a, b in zip(ours, theirs):
        np.testing.assert_allclose(np.array(a), b, rtol=1e-12, atol=1e-12)
    speeds = np.linspace(0.0, 10.0, 11)
    their_eig, _ = model.calc_eigen(v=speeds)
    for v, e in zip(speeds, their_eig):
        e = e[np.lexsort((e.imag, -e.real))]
        np.testing.assert_allclose(riding_model.eigenvalues(ours, v, g), e, atol=1e-9)
    # The two bicycles differ: this is not the benchmark again.
    assert abs(ours[0][0][0] - PAPER_M[0][0]) > 10.0


def test_prototype_locked_at_rest_matches_the_standing_model():
    d = riding_model.standing_consistency(load_params())
    assert d["ok"]
    for key in ("roll_inertia_kg_m2", "gravity_torque_n_m"):
        standing, riding, rel = d[key]
        assert abs(rel) < 1e-3, key


def test_inconsistent_geometry_is_flagged():
    p = load_params().replace(geometry__rear_frame_z_m=-0.06)
    d = riding_model.standing_consistency(p)
    assert not d["ok"]
    assert d["gravity_torque_n_m"][2] > 0.05


def test_geometry_only_file_needs_all_keys(tmp_path):
    text = open(BENCHMARK).read().replace("trail_m = 0.08\n", "")
    path = tmp_path / "bike.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"geometry\.trail_m is missing"):
        load_geometry(str(path))


def test_heights_must_be_negative_and_frames_rigid(tmp_path):
    with pytest.raises(ConfigError, match=r"geometry\.rear_frame_z_m = 0.9 is not physical: expected < 0"):
        load_params().replace(geometry__rear_frame_z_m=0.9)
    with pytest.raises(ConfigError, match=r"front_frame_ixz_kg_m2 = 0.1 is not physical"):
        load_params().replace(geometry__front_frame_ixz_kg_m2=0.1)


class _Geometry:
    def __init__(self, values):
        self.__dict__.update(values)


def _with(geometry, **changes):
    values = {k: getattr(geometry, k) for k in GEOMETRY_KEYS}
    values.update(changes)
    return _Geometry(values)
