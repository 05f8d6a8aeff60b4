"""gimbal_model.checks: the per-step finite and magnitude checks give numpy's answers; the
config checks accept what they should and say why they reject."""
import math

import numpy as np
import pytest

from gimbal_model.checks import (all_finite, any_exceeds, frozen_array, require_finite_values,
                                 require_one_of, require_positive)

SPECIAL = [0.0, -0.0, 1.0, -2.5, 1e308, -1e308, 5e-324, math.inf, -math.inf, math.nan]


def _cases(rng):
    out = [np.array([]), np.array([1.0]), np.zeros(2), np.zeros((3, 3)), np.ones(40)]
    for n in (1, 2, 3, 6, 16, 17, 40):
        for _ in range(30):
            with np.errstate(over='ignore'):  # 1e308 * 1e3 -> inf: one more special value
                out.append(rng.choice(SPECIAL, size=n) * rng.choice([1.0, 1e-3, 1e3]))
    for _ in range(30):
        out.append(rng.choice(SPECIAL, size=(3, 3)))
    return out


def test_all_finite_matches_numpy(rng):
    cases = _cases(rng)
    for v in cases:
        assert all_finite(v) == bool(np.all(np.isfinite(v))), v
        assert all_finite(v.tolist() if v.ndim == 1 else v) == bool(np.all(np.isfinite(v)))
    for a, b in zip(cases[:-1], cases[1:]):
        assert all_finite(a, b) == bool(np.all(np.isfinite(a)) and np.all(np.isfinite(b)))


@pytest.mark.parametrize('limit', [0.0, 1.0, 100.0, 1e308])
def test_any_exceeds_matches_numpy(rng, limit):
    for v in _cases(rng):
        want = bool(np.any(np.abs(v) > limit))
        assert any_exceeds(v, limit) == want, (v, limit)
        if v.ndim == 1:
            assert any_exceeds(v.tolist(), limit) == want


def test_nan_exceeds_nothing_but_is_not_finite():
    v = np.array([math.nan, 200.0])
    assert any_exceeds(v, 100.0) and not any_exceeds(v, 300.0)
    assert not any_exceeds(np.array([math.nan, 1.0]), 100.0)
    assert not all_finite(v) and all_finite(np.array([1.0, 2.0]), [3.0])
    assert all_finite()


class _Cfg:
    def __init__(self, **fields):
        self.__dict__.update(fields)


class _Error(ValueError):
    pass


@pytest.mark.parametrize('value, allow_zero, ok', [
    (1e-9, False, True), (0.0, False, False), (-1.0, False, False), (0.0, True, True),
    (-1e-12, True, False), (math.inf, True, False), (math.nan, False, False),
    (math.nan, True, False)])
def test_require_positive_accepts_exactly_the_finite_positive_values(value, allow_zero, ok):
    cfg = _Cfg(good=1.0, x=value)
    if ok:
        require_positive(cfg, ('good', 'x'), _Error, allow_zero=allow_zero)
        return
    sign = '>=' if allow_zero else '>'
    with pytest.raises(_Error, match=rf'^ns\.x must be finite and {sign} 0, got {value}$'):
        require_positive(cfg, ('good', 'x'), _Error, allow_zero=allow_zero, prefix='ns.')


def test_require_positive_names_the_first_bad_field_in_order():
    with pytest.raises(_Error, match='^b must'):
        require_positive(_Cfg(a=1.0, b=0.0, c=-1.0), ('a', 'b', 'c'), _Error)


@pytest.mark.parametrize('value, ok', [
    ((0.0, -1.0, 2.0), True), ((0.0, 1.0), False), ((0.0, 1.0, 2.0, 3.0), False),
    ((0.0, math.nan, 1.0), False), ((math.inf, 0.0, 0.0), False)])
def test_require_finite_values_checks_count_and_finiteness(value, ok):
    cfg = _Cfg(v=value)
    if ok:
        require_finite_values(cfg, ('v',), 3, _Error, labels='[x, y, z]')
        return
    with pytest.raises(_Error) as err:
        require_finite_values(cfg, ('v',), 3, _Error, labels='[x, y, z]', prefix='p.')
    assert str(err.value) == f'p.v needs 3 finite values [x, y, z], got {list(value)}'


@pytest.mark.parametrize('value, ok', [
    ('b', True), ('c', True), ('B', False), ('', False), (None, False), (1, False)])
def test_require_one_of_accepts_exactly_the_choices_and_lists_them(value, ok):
    if ok:
        require_one_of('ns.mode', value, ('b', 'c'), _Error)
        return
    with pytest.raises(_Error) as err:
        require_one_of('ns.mode', value, ['b', 'c'], _Error, hint=' (or a file)')
    assert str(err.value) == f"ns.mode must be one of ('b', 'c'), got {value!r} (or a file)"


def _choice_fields():
    """Every string field with choices of the core's config dataclasses, as pytest params of
    (config, field, choices, error)."""
    from gimbal_sim.base_motion import PROFILES, BaseMotionConfig, BaseMotionError
    from gimbal_sim.flight_path import (FLIGHT_PATHS, ORBIT_DIRECTIONS, PATH_ATTITUDES,
                                        FlightPathConfig, FlightPathError)
    from gimbal_sim.imu_config import (ATTITUDE_OUTPUTS, ESTIMATORS, IMU_GRADES, ImuConfig,
                                       ImuConfigError)
    from gimbal_sim.joint_world import FRICTION_MODELS, FrictionConfig, JointWorldError
    from gimbal_sim.payload_imu import PayloadImuConfig, PayloadImuError
    from gimbal_sim.simulator import PLANT_BACKENDS, SimulatorConfig, SimulatorConfigError
    from los_stabilizer.attitude_source import (ATTITUDE_SOURCES, AttitudeSourceConfig,
                                                AttitudeSourceError)
    from los_stabilizer.pointing import AXIS_MODES, LOSS_ACTIONS, PointingConfig, PointingError
    cases = [
        (BaseMotionConfig, 'profile', PROFILES, BaseMotionError),
        (FlightPathConfig, 'profile', FLIGHT_PATHS, FlightPathError),
        (FlightPathConfig, 'attitude', PATH_ATTITUDES, FlightPathError),
        (FlightPathConfig, 'direction', ORBIT_DIRECTIONS, FlightPathError),
        (ImuConfig, 'grade', IMU_GRADES, ImuConfigError),
        (ImuConfig, 'attitude', ATTITUDE_OUTPUTS, ImuConfigError),
        (ImuConfig, 'estimator', ESTIMATORS, ImuConfigError),
        (FrictionConfig, 'model', FRICTION_MODELS, JointWorldError),
        (PayloadImuConfig, 'grade', IMU_GRADES[1:], PayloadImuError),
        (SimulatorConfig, 'plant_backend', PLANT_BACKENDS, SimulatorConfigError),
        (AttitudeSourceConfig, 'source', ATTITUDE_SOURCES, AttitudeSourceError),
        (PointingConfig, 'yaw_mode', AXIS_MODES, PointingError),
        (PointingConfig, 'pitch_mode', AXIS_MODES, PointingError),
        (PointingConfig, 'command_loss_action', LOSS_ACTIONS, PointingError),
    ]
    return [pytest.param(*case, id=f'{case[0].__name__}.{case[1]}') for case in cases]


@pytest.mark.parametrize('config, name, choices, error', _choice_fields())
def test_every_config_rejects_a_value_outside_its_choices_with_the_list(config, name, choices,
                                                                        error):
    config()   # the defaults are valid
    with pytest.raises(error) as err:
        config(**{name: 'no_such_choice'})
    assert f"must be one of {tuple(choices)}, got 'no_such_choice'" in str(err.value)
    assert issubclass(error, ValueError)


@pytest.mark.parametrize('field, value', [
    ('ramp_s', math.nan), ('bandwidth_hz', math.nan), ('maneuver_duration_s', math.inf),
    ('rms_rad', math.nan), ('rms_rad', -0.1), ('bandwidth_hz', 0.0)])
def test_base_motion_rejects_a_non_finite_or_negative_setting(field, value):
    # NaN passed the hand-written "x <= 0" checks these replaced.
    from gimbal_sim.base_motion import BaseMotionConfig, BaseMotionError
    with pytest.raises(BaseMotionError, match=rf'^base_motion\.{field} must be finite and'):
        BaseMotionConfig(**{field: value})


@pytest.mark.parametrize('value', [math.inf, math.nan, 0.0])
def test_payload_imu_rejects_a_rate_that_is_not_finite_and_positive(value):
    from gimbal_sim.payload_imu import PayloadImuConfig, PayloadImuError
    with pytest.raises(PayloadImuError, match=r'^payload_imu\.rate_hz must be finite and > 0'):
        PayloadImuConfig(rate_hz=value)


def test_frozen_array_copies_reshapes_and_freezes():
    given = np.array([[1.0, 2.0, 3.0]])
    out = frozen_array(given, 3, 'v', _Error)
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])
    assert out.shape == (3,) and not out.flags.writeable
    assert given.flags.writeable, 'the caller\'s array must not be frozen'
    np.testing.assert_array_equal(frozen_array(2.5, (2,), 'v', _Error, broadcast=True), [2.5, 2.5])
    assert frozen_array(range(9), (3, 3), 'm', _Error)[2, 1] == 7.0


@pytest.mark.parametrize('value, options, message', [
    ([1.0, 2.0], {}, 'v: expected 3 values, got 2'),
    (1.0, {}, 'v: expected 3 values, got 1'),
    ([1.0, math.nan, 0.0], {}, 'v: values must be finite, got [1.0, nan, 0.0]'),
    ([1.0, math.inf, 0.0], {}, 'v: values must be finite, got [1.0, inf, 0.0]'),
    ([1.0, -math.inf, 0.0], {'allow_inf': True}, 'v: values must be finite, got [1.0, -inf, 0.0]'),
    ([1.0, 0.0, 2.0], {'positive': True}, 'v: values must be > 0, got [1.0, 0.0, 2.0]'),
    ([1.0, -1e-9, 2.0], {'nonnegative': True}, 'v: values must be >= 0, got [1.0, -1e-09, 2.0]')])
def test_frozen_array_rejects_with_the_reason(value, options, message):
    with pytest.raises(_Error) as err:
        frozen_array(value, 3, 'v', _Error, **options)
    assert str(err.value) == message


def test_frozen_array_takes_plus_inf_only_when_allowed_and_the_gains_do_not_freeze_the_caller():
    np.testing.assert_array_equal(frozen_array([1.0, math.inf, 0.0], 3, 'v', _Error,
                                               allow_inf=True, nonnegative=True),
                                  [1.0, math.inf, 0.0])
    from gimbal_control.laws.config import AdaptiveConfig, PidGains
    kp = np.array([30.0, 40.0])
    gains = PidGains(kp=kp, kd=[1.0, 2.0], ki=0.0)
    assert kp.flags.writeable and not gains.kp.flags.writeable
    np.testing.assert_array_equal(gains.ki, [0.0, 0.0])
    km = np.full(16, 0.01)
    AdaptiveConfig(km=km)
    assert km.flags.writeable
