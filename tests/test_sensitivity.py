"""Parameter sensitivities (wheelrail.analysis.sensitivity, wheelrail.io.sensitivity_config,
wheelrail.jobs.sensitivity): the parameter table (vehicle-file keys, units, get/set), reverse
and forward mode against central finite differences, the critical-speed derivative by the
implicit-function theorem against central differences of the bisection, outputs and CLI.

Agreement criterion for the all-parameter check: elasticities e = s/f·df/dp with the scale
s = |p| (1 in SI units where p = 0, e.g. a wheelset at x = 0). Every parameter with
|e_fd| above the floor 1e-4·max|e_fd| must agree to 1e-4 relative; below the floor the
absolute difference must stay under 1e-4 of the floor (1e-8·max|e|)."""

import csv
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail import cli
from wheelrail.analysis import sensitivity as S
from wheelrail.dynamics import parameters as P
from wheelrail.dynamics.stability import critical_speed
from wheelrail.io.sensitivity_config import (SensitivityConfigError, load_sensitivity_config,
                                             write_sensitivity_table)
from wheelrail.io.vehicle_file import SCHEMA
from wheelrail.plotting.sensitivity import plot_elasticities


@pytest.fixture(scope="module")
def loco():
    return wr.bundled_vehicle("loco_2te116_worn")


@pytest.fixture(scope="module")
def elastic():
    return wr.bundled_vehicle("wheelset_elastic")


@pytest.fixture(scope="module")
def elastic_vc_table(elastic):
    return S.sensitivities(elastic, "linear_critical_speed")


def _fd_elasticities(f, p0, rel=1e-5):
    """Central differences of f at p0 (all parameters in one vmapped batch), as elasticities."""
    scale = np.where(p0 != 0, np.abs(p0), 1.0)
    steps = np.eye(p0.size) * (rel * scale)
    batch = jax.jit(jax.vmap(f))
    fp = np.asarray(batch(jnp.asarray(p0 + steps)))
    fm = np.asarray(batch(jnp.asarray(p0 - steps)))
    f0 = float(jax.jit(f)(jnp.asarray(p0)))
    return scale * (fp - fm) / (2 * rel * scale) / f0, scale, f0


def _check_elasticities(e_ad, e_fd, rtol=1e-4, floor_rel=1e-4):
    floor = floor_rel * np.max(np.abs(e_fd))
    big = np.abs(e_fd) > floor
    rel = np.abs(e_ad[big] - e_fd[big]) / np.abs(e_fd[big])
    assert rel.max() < rtol, f"worst relative error {rel.max():.2e}"
    assert np.max(np.abs(e_ad[~big] - e_fd[~big]), initial=0.0) < rtol * floor
    return int(big.sum()), float(rel.max())


# ------------------------------------------------------------------------- parameter table

def test_parameter_table_lists_every_float_scalar(loco):
    table = P.parameter_table(loco)
    names = [p.name for p in table]
    assert len(names) == len(set(names)) == 98
    for name in ("wheelset.mass[0]", "wheelset.mass[5]", "primary.k_y[3]", "geometry.conicity",
                 "geometry.half_contact_base", "wheelset.axle_load[2]", "creep.cx", "flange.f0",
                 "carbody.mass", "layout.bogie_x[1]", "layout.wheelset_x[4]", "traction.c2"):
        assert name in names
    by = {p.name: p for p in table}
    assert by["wheelset.mass[0]"].value == 3800.0 and by["wheelset.mass[0]"].unit == "kg"
    assert by["primary.k_psi[2]"].unit == "N m/rad"
    assert by["geometry.conicity"].value == pytest.approx(0.19) and by["geometry.conicity"].unit == "-"
    assert by["flange.rail_stiffness"].unit == "N/m" and by["creep.psi0"].unit == "-"
    # the file's axle load (226 kN), twice the model's wheel load
    assert by["wheelset.axle_load[0]"].value == 226e3 and by["wheelset.axle_load[0]"].unit == "N"
    # the one field with no vehicle-file key keeps its model path
    assert [p.name for p in table if not p.in_file] == ["carbody.x"]
    # a changed copy, the original untouched
    m2 = P.with_parameters(loco, {"geometry.conicity": 0.3, "primary.k_y[1]": 5e7})
    assert float(m2.geometry.conicity) == 0.3 and float(m2.primary.k_y[1]) == 5e7
    assert float(m2.primary.k_y[0]) == 1e8 and float(loco.geometry.conicity) == pytest.approx(0.19)
    # a bare leaf name selects every element
    _, _, params = S.parameter_function(loco, "max_flange_force", ["primary.k_y", "flange.f0"])
    assert [p.name for p in params] == [f"primary.k_y[{k}]" for k in range(6)] + ["flange.f0"]


def test_unknown_parameter_result_and_mode_are_refused(loco):
    with pytest.raises(ValueError, match="unknown parameter 'geometry.conicty'.*did you mean "
                                         "geometry.conicity"):
        S.sensitivities(loco, "max_flange_force", ["geometry.conicty"])
    with pytest.raises(ValueError, match="index 6 out of range"):
        S.sensitivities(loco, "max_flange_force", ["primary.k_y[6]"])
    with pytest.raises(ValueError, match="unknown result 'max_force'"):
        S.sensitivities(loco, "max_force")
    with pytest.raises(ValueError, match="mode"):
        S.sensitivities(loco, "max_flange_force", ["flange.f0"], mode="sideways")
    with pytest.raises(ValueError, match="settle"):
        S.max_flange_force(30.0, 2.0, settle=3.0)


def test_plain_function_and_auto_mode(elastic):
    """A plain f(model); "auto" takes forward mode for a few parameters, reverse for many."""
    def f(model):
        return model.geometry.conicity ** 2 * model.creep.psi0 + jnp.sum(model.wheelsets.mass)

    few = S.sensitivities(elastic, f, ["geometry.conicity", "creep.psi0"])
    many = S.sensitivities(elastic, f)
    assert few.mode == "forward" and many.mode == "reverse"
    c, psi0 = 0.05, float(elastic.creep.psi0)
    assert few.derivative("geometry.conicity") == pytest.approx(2 * c * psi0, rel=1e-12)
    assert many.derivative("creep.psi0") == pytest.approx(c * c, rel=1e-12)
    assert many.derivative("wheelset.mass[0]") == pytest.approx(1.0)
    assert many.derivative("primary.k_y[0]") == 0.0


def test_derivatives_are_per_unit_of_the_file_value(elastic):
    """``wheelset.axle_load`` is 2 x the model's wheel load: its derivative is half that per
    wheel load, its value twice, the elasticity the same; a deprecated name is the same row."""
    def f(model):
        return jnp.sum(model.wheelsets.wheel_load ** 2) * model.geometry.b

    tab = S.sensitivities(elastic, f, ["wheelset.axle_load", "geometry.half_contact_base"])
    q, b = float(elastic.wheelsets.wheel_load[0]), float(elastic.geometry.b)
    assert set(tab.names) == {"wheelset.axle_load[0]", "geometry.half_contact_base"}
    row = next(r for r in tab.rows if r["name"] == "wheelset.axle_load[0]")
    assert row["value"] == 2 * q and row["unit"] == "N"
    assert row["derivative"] == pytest.approx(2 * q * b / 2, rel=1e-12)
    assert row["elasticity"] == pytest.approx(2.0, rel=1e-12)
    with pytest.warns(DeprecationWarning, match="geometry.half_contact_base"):
        old = S.sensitivities(elastic, f, ["geometry.b"])
    assert old.names == ["geometry.half_contact_base"]
    assert old.derivative("geometry.half_contact_base") == pytest.approx(q * q, rel=1e-12)
    with pytest.raises(ValueError, match="wheelset.axle_load"):
        S.sensitivities(elastic, f, ["wheelsets.wheel_load"])


def test_set_get_round_trip_and_units_of_every_parameter(loco):
    """Every parameter: set then get gives the value back (file units), only its own field
    changes, and a file key's unit is the SI unit of its vehicle-file dimension."""
    dims = {}
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            dims.setdefault(f"{section.split('.')[0]}.{key}", spec[0].removesuffix("[]"))
    leaves0 = jax.tree_util.tree_leaves(loco)
    for p in P.parameter_table(loco):
        assert P.resolve(loco, p.name) == p
        m = P.set_parameter(loco, p.name, 1.25 * p.value + 1.0)
        assert float(P.get_parameter(m, p.name)) == pytest.approx(1.25 * p.value + 1.0,
                                                                  rel=1e-15), p.name
        changed = [i for i, (a, b) in enumerate(zip(leaves0, jax.tree_util.tree_leaves(m)))
                   if not np.array_equal(np.asarray(a), np.asarray(b))]
        assert len(changed) == 1, p.name
        if p.in_file:
            assert p.dimension == dims[p.key], p.name
            if p.key.startswith("traction."):
                assert p.unit.startswith("N")  # per kN of weight
            else:
                assert p.unit == P.si_unit(p.dimension), p.name
    # a whole per-body field: every element; traced values work (vmap)
    m = P.set_parameter(loco, "wheelset.axle_load", 2e5)
    np.testing.assert_array_equal(np.asarray(m.wheelsets.wheel_load), np.full(6, 1e5))
    f = jax.vmap(lambda v: P.get_parameter(P.set_parameter(loco, "primary.k_psi[2]", v),
                                           "primary.k_psi[2]"))
    np.testing.assert_array_equal(f(jnp.array([1.0, 2.0])), [1.0, 2.0])
    assert [P.si_unit(d) for d in ("force", "damping", "rot_damping", "inertia", "speed")] == \
        ["N", "N s/m", "N m s/rad", "kg m2", "m/s"]


def test_heartbeat_reports_while_a_call_blocks():
    import time

    from wheelrail._util.progress import heartbeat

    lines = []
    with heartbeat(lines.append, "computing x", every=0.05):
        time.sleep(0.3)
    assert len(lines) >= 3 and all(line.startswith("computing x ... ") for line in lines)
    with heartbeat(None, "silent"):
        pass


def test_smooth_max_bounds():
    x = jnp.array([1.0, 5.0, 4.9, -3.0])
    sm = float(S.smooth_max(x, 0.1))
    assert 5.0 <= sm <= 5.0 + 0.1 * np.log(4)
    assert float(S.smooth_max(x, 0.1, x < 4.95)) == pytest.approx(4.9, abs=0.1 * np.log(3))


# --------------------------------------------------------- derivatives through the solve

@pytest.mark.slow
def test_max_flange_force_every_parameter_matches_central_differences(loco):
    """All 98 parameters of the worn locomotive, 2 s at 30 m/s with flange contact (start:
    leading bogie and wheelsets at 9 mm, flange clearance 10 mm; N2 peaks ~15.7 kN at 1.75 s),
    constant step 1 ms: one reverse pass against 196 runs of central differences."""
    res = S.max_flange_force(30.0, 2.0, kick=0.009, fixed_dt=1e-3)
    table = S.sensitivities(loco, res, mode="reverse")
    assert table.mode == "reverse" and len(table.rows) == 98
    assert table.value > 10e3  # flange contact happened
    f, p0, params = S.parameter_function(loco, res)
    e_fd, scale, f0 = _fd_elasticities(f, p0)
    assert f0 == pytest.approx(table.value, rel=1e-12)
    e_ad = np.array([scale[i] * table.derivative(p.name) / f0 for i, p in enumerate(params)])
    n_checked, _ = _check_elasticities(e_ad, e_fd)
    assert n_checked >= 50
    # issue 16: the default is the hard peak (no smoothing bias), checked against central
    # differences of that peak for creep, conicity and flange clearance, to 1e-3
    assert "hard max" in table.description
    for name in ("creep.dy", "creep.cx", "geometry.conicity", "geometry.flange_clearance"):
        i = [p.name for p in params].index(name)
        assert e_ad[i] == pytest.approx(e_fd[i], rel=1e-3), (name, e_ad[i], e_fd[i])
    # grouped parameters: the elasticity of scaling every element together, against central
    # differences of that scaling (issue 16: total axle load, wheelbase ...)
    groups = {g["name"]: g for g in table.groups}
    fj = jax.jit(f)
    for key in ("wheelset.axle_load", "layout.wheelset_x"):
        sel = np.array([p.name.split("[")[0] == key for p in params])
        h = 1e-5
        fp = float(fj(jnp.asarray(np.where(sel, p0 * (1 + h), p0))))
        fm = float(fj(jnp.asarray(np.where(sel, p0 * (1 - h), p0))))
        e_group = (fp - fm) / (2 * h) / f0
        assert groups[key]["n"] == 6
        assert groups[key]["elasticity"] == pytest.approx(e_group, rel=1e-3), (key, e_group)
    assert "groups (every element scaled together)" in table.format()
    # the table is ranked by |elasticity|
    el = [abs(r["elasticity"]) for r in table.rows]
    assert el == sorted(el, reverse=True)


def test_forward_and_reverse_agree_with_fit_loss(elastic):
    """A residual function wrapped by fit_loss; forward mode (jacfwd) and reverse mode agree
    with each other and with central differences on a 1 s run of the elastic wheelset."""
    from wheelrail.dynamics.simulation import solve

    ts = jnp.linspace(0.0, 1.0, 201)
    target = 0.004 * jnp.cos(2 * jnp.pi * 2.0 * ts)

    def residuals(model, adjoint):
        y0 = model.initial_state(40.0, **{"ws1.y": 0.008})
        raw = solve(model, 40.0, y0, ts, solver="tsit5", fixed_dt=1e-3, max_steps=1100,
                    adjoint=adjoint)
        return (raw.ys[:, 0] - target) / 0.004

    loss = S.fit_loss(residuals)
    names = ["geometry.conicity", "creep.psi0", "primary.k_y[0]", "wheelset.mass[0]",
             "flange.f0", "geometry.flange_clearance"]
    fwd = S.sensitivities(elastic, loss, names, mode="forward")
    rev = S.sensitivities(elastic, loss, names, mode="reverse")
    assert fwd.mode == "forward" and rev.mode == "reverse"
    d_f = np.array([fwd.derivative(n) for n in names])
    d_r = np.array([rev.derivative(n) for n in names])
    np.testing.assert_allclose(d_r, d_f, rtol=1e-9)
    f, p0, _ = S.parameter_function(elastic, loss, names)
    e_fd, scale, f0 = _fd_elasticities(f, p0)
    _check_elasticities(scale * d_r / f0, e_fd)


@pytest.mark.slow
def test_reverse_mode_exact_where_default_checkpoints_were_not(loco):
    """A 2.5 s constant-step run: with diffrax's adjoint and solve's 128 checkpoints reverse
    mode was off by 3.6e-5; now (no workaround in sensitivities; its save grid is on the step
    grid, so the solve is wheelrail's scan, JAX's own reverse mode, docs/adjoint.md §3b) it
    agrees with forward mode to round-off."""
    res = S.yaw_amplitude(30.0, 2.5)
    names = ["geometry.conicity", "creep.psi0"]
    fwd = S.sensitivities(loco, res, names, mode="forward")
    rev = S.sensitivities(loco, res, names, mode="reverse")
    for n in names:
        assert rev.derivative(n) == pytest.approx(fwd.derivative(n), rel=1e-9)


@pytest.mark.slow
def test_wavelength_crossings_and_linear_match_central_differences(loco):
    """Both wavelength estimates (zero crossings of a 4 s run; 2πV/Im λ) against central
    differences; ~21.6 m (crossings, the paper's 21.6 m) and ~19.8 m (linear)."""
    names = ["geometry.conicity", "creep.psi0", "flange.f0"]
    for res, jit in ((S.wavelength(30.0, 4.0), True), (S.wavelength(30.0, method="linear"), False)):
        tab = S.sensitivities(loco, res, names, mode="forward")
        assert 15.0 < tab.value < 25.0
        f, p0, _ = S.parameter_function(loco, res, names)
        f = jax.jit(f) if jit else f
        for i, n in enumerate(names[:2]):
            h = np.zeros(len(names))
            h[i] = 1e-5 * p0[i]
            fd = (float(f(jnp.asarray(p0 + h))) - float(f(jnp.asarray(p0 - h)))) / (2 * h[i])
            assert tab.derivative(n) == pytest.approx(fd, rel=1e-4), (res.description, n)


# -------------------------------------------------- critical speed: implicit-function theorem

def _vc_fd(model, name, rel=1e-4):
    v = P.resolve(model, name).value
    h = rel * abs(v)
    vp = critical_speed(P.with_parameters(model, {name: v + h}), tol=1e-11).speed
    vm = critical_speed(P.with_parameters(model, {name: v - h}), tol=1e-11).speed
    return (vp - vm) / (2 * h), v


@pytest.mark.parametrize("vehicle", ["wheelset_elastic",
                                     pytest.param("loco_2te116_worn", marks=pytest.mark.slow)])
def test_critical_speed_derivative_matches_central_differences(vehicle, elastic_vc_table):
    model = wr.bundled_vehicle(vehicle)
    names = ["geometry.conicity", "primary.k_psi[0]", "creep.cy", "flange.f0"]
    tab = (elastic_vc_table if vehicle == "wheelset_elastic"
           else S.sensitivities(model, "linear_critical_speed", names))
    assert tab.mode == "ift"
    assert tab.value == pytest.approx(critical_speed(model).speed, rel=1e-3)
    for n in names[:3]:
        fd, _ = _vc_fd(model, n)
        assert tab.derivative(n) == pytest.approx(fd, rel=1e-4), n
    # flange friction has no effect on the linearised motion at the centred equilibrium
    fd, f0 = _vc_fd(model, "flange.f0")
    assert abs(fd) * f0 / tab.value < 1e-9
    assert abs(tab.derivative("flange.f0")) * f0 / tab.value < 1e-12
    assert tab.elasticity("geometry.conicity") < 0  # more conicity, lower critical speed


def test_outputs_csv_and_figure(tmp_path, elastic_vc_table):
    path = tmp_path / "s.csv"
    write_sensitivity_table(path, elastic_vc_table)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# linear_critical_speed = ")
    rows = list(csv.DictReader(lines[1:]))
    assert len(rows) == len(elastic_vc_table.rows) == len(P.parameter_table(wr.bundled_vehicle("wheelset_elastic")))
    assert rows[0]["rank"] == "1" and rows[0]["name"] == elastic_vc_table.rows[0]["name"]
    fig = plot_elasticities(elastic_vc_table, top=20)
    assert len(fig.axes[0].patches) == 20
    from wheelrail.plotting.figures import save

    save(fig, tmp_path / "e.png")
    assert (tmp_path / "e.png").stat().st_size > 1000


# ------------------------------------------------------------------------------ command line

def _config(tmp_path, body):
    p = tmp_path / "sens.toml"
    p.write_text("[sensitivity]\n" + body)
    return str(p)


def test_cli_sensitivity_writes_table_json_and_figure(tmp_path, capsys):
    cfg = _config(tmp_path, 'vehicle = "wheelset_elastic"\nresult = "linear_critical_speed"\n'
                            'parameters = ["geometry.conicity", "primary.k_psi", "flange.f0"]\n')
    out = tmp_path / "out"
    assert cli.main(["sensitivity", cfg, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    text = captured.out
    assert "linear_critical_speed" in text and "geometry.conicity" in text
    assert "compiling and computing" in captured.err and "computed in" in captured.err
    for name in ("sensitivity.csv", "sensitivity.json", "elasticities.png"):
        assert (out / name).exists()
    import json

    doc = json.loads((out / "sensitivity.json").read_text())
    assert doc["mode"] == "ift" and len(doc["parameters"]) == 3


@pytest.mark.parametrize("body, message", [
    ('result = "max_force"\n', "unknown result 'max_force'"),
    ('parameters = ["geometry.conicty"]\n', "unknown parameter 'geometry.conicty'"),
    ('parameters = ["primary.k_y[9]"]\n', "out of range"),
    ('parameters = ["geometry.flange_thinning"]\n', "has no parameter 'geometry.flange_thinning'"),
    ('result = "wavelength"\nmethod = "fourier"\n', "method"),
    ('speed = "30 kg"\n', "speed"),
    ('mode = "both"\n', "mode"),
    ('colour = "red"\n', "unknown key"),
    ('vehicle = "no_such_vehicle"\n', "vehicle"),
])
def test_cli_sensitivity_bad_input_is_one_line(tmp_path, capsys, body, message):
    cfg = _config(tmp_path, body)
    assert cli.main(["sensitivity", cfg, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wheelrail: error: ") and message in err and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_config_takes_vehicle_file_keys_and_refuses_a_typo_before_compiling(tmp_path):
    cfg = _config(tmp_path, 'vehicle = "wheelset_elastic"\nresult = "linear_critical_speed"\n'
                            'parameters = ["geometry.half_contact_base", "wheelset.axle_load[0]",'
                            ' "creep.cx", "primary.k_psi"]\n')
    loaded = load_sensitivity_config(cfg)
    assert loaded["names"][1] == "wheelset.axle_load[0]"
    bad = _config(tmp_path, 'vehicle = "wheelset_elastic"\nparameters = ["flange.f00"]\n')
    t0 = time.perf_counter()
    with pytest.raises(SensitivityConfigError) as e:
        load_sensitivity_config(bad)
    msg = str(e.value)
    assert "\n" not in msg and "did you mean flange.f0" in msg
    assert time.perf_counter() - t0 < 10.0  # nothing compiled


def test_fit_parameters_take_the_same_keys(loco):
    """Identification's parameters (cx, f0 …) are addressed by the same vehicle-file keys."""
    from wheelrail.analysis.identification import (ALL_KEYS, FILE_KEYS, ParameterSpace,
                                                   fit_key, model_parameters)

    start = model_parameters(loco)
    for short in ALL_KEYS:
        p = P.resolve(loco, FILE_KEYS[short])
        assert fit_key(p.name) == short and p.value == start[short]
    space = ParameterSpace(("creep.cx", "flange.f0"), {"creep.psi0": 0.4})
    assert space.free == ("cx", "f0") and space.fixed == {"psi0": 0.4}
    with pytest.raises(ValueError, match="did you mean creep.psi0"):
        fit_key("creep.psi")
