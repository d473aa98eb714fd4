"""The LTV-MPC: tracks straight and L-shaped references, respects input and rate limits, is repeatable."""

import math

import numpy as np
import osqp
import pytest

from sim.mpc import LtvMpc, MpcParams, build_qp_loops, wrap_angle
from sim.refpath import RefPath


def unicycle(state, v, w, dt):
    x, y, th = state
    if abs(w) > 1e-9:
        return (
            x + v / w * (math.sin(th + w * dt) - math.sin(th)),
            y - v / w * (math.cos(th + w * dt) - math.cos(th)),
            th + w * dt,
        )
    return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th


def run(points, start, params=MpcParams(), steps=600, fast=True):
    """Apply the MPC's first input unmodified each step; return states, inputs and cross-track errors."""
    ref = RefPath(points, v_max=params.v_max, w_max=params.w_max, a_max=0.8 * params.a_max)
    mpc = LtvMpc(params, fast=fast)
    assert (mpc._ext is not None) == fast
    state, u, idx = start, (0.0, 0.0), 0
    states, inputs, errors = [], [], []
    for k in range(steps):
        res = mpc.control(state, ref.window(k * params.dt, params.horizon, params.dt), u)
        assert res.ok
        u = (res.v, res.w)
        state = unicycle(state, *u, params.dt)
        idx = ref.project(state[0], state[1], idx)
        states.append(state)
        inputs.append(u)
        errors.append(ref.cross_track(state[0], state[1], idx))
        if math.dist(state[:2], ref.goal) < 0.02 and abs(u[0]) < 0.01:
            break
    return ref, np.array(states), np.array(inputs), np.array(errors)


def test_tracks_a_straight_line_from_a_lateral_offset():
    _ref, states, _inputs, errors = run([(0.0, 0.0), (8.0, 0.0)], (0.0, 0.15, 0.0))
    assert abs(errors[0]) > 0.1
    assert np.abs(errors[len(errors) // 2 :]).max() < 0.01  # converged onto the line
    assert math.dist(states[-1][:2], (8.0, 0.0)) < 0.03


def test_tracks_an_l_shaped_path_within_two_centimetres_rms():
    _ref, states, _inputs, errors = run([(0.0, 0.0), (6.0, 0.0), (6.0, 5.0)], (0.0, 0.0, 0.0))
    assert math.dist(states[-1][:2], (6.0, 5.0)) < 0.03
    assert np.sqrt(np.mean(errors**2)) < 0.02
    assert np.abs(errors).max() < 0.05
    assert wrap_angle(states[-1][2] - math.pi / 2) == pytest.approx(0.0, abs=0.1)


def test_respects_input_and_rate_limits():
    p = MpcParams(v_max=0.6, w_max=0.8, a_max=0.5, alpha_max=1.5)
    _, _, inputs, _ = run([(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)], (0.0, 0.0, 0.0), p, steps=900)
    slack = 2e-3  # OSQP's tolerance
    assert inputs[:, 0].max() <= p.v_max + slack and inputs[:, 0].min() >= p.v_min - slack
    assert np.abs(inputs[:, 1]).max() <= p.w_max + slack
    rates = np.abs(np.diff(np.vstack([[0.0, 0.0], inputs]), axis=0))
    assert rates[:, 0].max() <= p.a_max * p.dt + slack
    assert rates[:, 1].max() <= p.alpha_max * p.dt + slack
    assert inputs[:, 0].max() > 0.55  # and it does use the speed it may


def test_direct_solver_calls_give_the_same_numbers_as_the_public_wrapper():
    a = run([(0.0, 0.0), (3.0, 0.0), (3.0, 2.0)], (0.0, 0.05, 0.1), fast=True)[2]
    b = run([(0.0, 0.0), (3.0, 0.0), (3.0, 2.0)], (0.0, 0.05, 0.1), fast=False)[2]
    assert a.tobytes() == b.tobytes()


def test_same_inputs_give_byte_identical_outputs():
    a = run([(0.0, 0.0), (3.0, 0.0), (3.0, 2.0)], (0.0, 0.05, 0.1))[2]
    b = run([(0.0, 0.0), (3.0, 0.0), (3.0, 2.0)], (0.0, 0.05, 0.1))[2]
    assert a.tobytes() == b.tobytes()


def test_in_place_updates_solve_the_same_qp_as_one_built_from_scratch():
    p = MpcParams(eps=1e-7, max_iter=20000)
    mpc = LtvMpc(p)
    ref = RefPath([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)], v_max=1.0, w_max=1.5, a_max=0.6)
    N, dt = p.horizon, p.dt
    for k, state in enumerate([(0.0, 0.02, 0.05), (0.6, -0.03, -0.1), (1.7, 0.1, 0.6)]):
        xr, yr, thr, vr, wr, cr, sr = window = ref.window(1.0 * k, N, dt)
        res = mpc.control(state, window, (0.3, 0.1))
        e0 = [state[0] - xr[0], state[1] - yr[0], float(wrap_angle(state[2] - thr[0]))]
        residual = np.column_stack(
            (
                xr[:N] + dt * vr[:N] * cr[:N] - xr[1:],
                yr[:N] + dt * vr[:N] * sr[:N] - yr[1:],
                thr[:N] + dt * wr[:N] - thr[1:],
            )
        )
        P, q, A, lo, hi = build_qp_loops(p, e0, cr[:N], sr[:N], vr[:N], wr[:N], residual, (0.3, 0.1))
        fresh = osqp.OSQP()
        fresh.setup(P, q, A, lo, hi, verbose=False, eps_abs=1e-9, eps_rel=1e-9, max_iter=50000, polishing=True)
        x = fresh.solve(raise_error=True).x
        nx = 3 * (N + 1)
        assert (res.v, res.w) == pytest.approx((vr[0] + x[nx], wr[0] + x[nx + 1]), abs=1e-4)


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"horizon": 0}, "horizon must be an integer"),
        ({"dt": 0.0}, "dt must be positive"),
        ({"v_min": 1.0}, "need v_min < v_max"),
    ],
)
def test_bad_mpc_parameters_are_rejected(fields, message):
    with pytest.raises(ValueError, match=message):
        MpcParams(**fields)
