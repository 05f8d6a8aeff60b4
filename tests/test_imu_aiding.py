"""The IMU's estimated attitude under the sustained acceleration of an orbit (no DDS): unaided,
the complementary filter takes the centripetal acceleration for gravity and tilts towards
atan(a / g) with the time constant 1 / k_P; aided (imu.acceleration_aiding_hz, as a
GNSS-aided AHRS), it stays level to within the low-pass lag of the aiding."""
import math

import numpy as np
import pytest

from gimbal_model.params import load_params
from gimbal_model.vec3 import angle_between
from gimbal_sim.flight_path import FlightPathConfig
from gimbal_sim.imu_config import ImuConfig
from gimbal_sim.simulator import Simulator, SimulatorConfig

ORBIT = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0)


def tilt_errors(aiding_hz: float, seconds: float = 8.0):
    imu = ImuConfig(attitude='estimated', acceleration_aiding_hz=aiding_hz,
                    accel_noise_density_m_s2_sqrt_hz=0.0, gyro_noise_density_rad_s_sqrt_hz=0.0,
                    heading_noise_rad=0.0)
    sim = Simulator(SimulatorConfig(flight_path=ORBIT, imu=imu), load_params())
    out = []
    for k in range(int(seconds * 1000)):
        base = sim.imu_due(k)
        for sample in sim.imu_ready(k):
            truth = base.rotation_world_from_base
            out.append(angle_between(sample.rotation_world_from_base[:, 2], truth[:, 2]))
    return np.array(out)


def test_unaided_filter_tilts_towards_the_centripetal_acceleration():
    e = tilt_errors(0.0)
    a_over_g = (25.0 ** 2 / 300.0) / 9.80665
    kp = ImuConfig().estimator_kp_rad_s
    # the first-order approach to atan(a/g), within 20 % (the filter's nonlinearity, the bias
    # integrator)
    assert e[-1] == pytest.approx(math.atan(a_over_g) * (1 - math.exp(-kp * 8.0)), rel=0.2)


def test_aided_filter_stays_level():
    e = tilt_errors(5.0)
    # the 5 Hz low-pass lags the acceleration rotating at V/R: |a| atan(W / (2 pi 5)) / g
    lag = (25.0 ** 2 / 300.0) * math.atan((25.0 / 300.0) / (2 * math.pi * 5.0)) / 9.80665
    assert e.max() < 2 * lag + 1e-5
    assert tilt_errors(0.0)[-1] > 50 * e[-1]
