"""The closed loop is wired once (gimbal_loop.wiring): the nodes over DDS in lockstep, the Python
offline loop and the compiled loop compute the same trajectory on one scenario, to 1e-9.

Scenario: the standard shake (1 Hz on every base axis), the stabilizer holding the LOS where
the gimbal points at start (no command, so nothing depends on when a command lands), the robust
law with the tuned gains on a controller model 30 % off in inertia, 1 s at 1 kHz; in the ideal
world (default IMU noise, seed 7, ideal encoder) and in the realistic one (LuGre friction,
cable, drive, vibration, industrial IMU with the estimated attitude, 18-bit encoder), there also
with the stabilizer's own attitude estimate (attitude.source estimate).

With commands (a joint target, then a LOS target, from the scenario commander): the stabilizer
with ``command_timing`` ``at_stamp`` and the commander sending each command ahead of its time
(``lead_s``), the nodes act on each command at the step of its stamp, as the Python loop does
with the same commands scheduled (:meth:`OuterLoop.schedule`): the same trajectory to 1e-9,
however late DDS delivered the commands.
"""
import os
import threading

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from dds import RELIABLE, NodeProcess, Probe
from gimbal_control.laws import make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_loop.closed_loop import simulate
from gimbal_loop.compiled_loop import simulate_los_hold
from gimbal_model.params import load_params
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.encoder import Encoder
from gimbal_sim.imu import ImuModel
from gimbal_sim.joint_world import JointWorld
from gimbal_sim.simulator import SimulatorConfig
from gimbal_sim.worlds import world_config, world_file
from los_stabilizer.parameters import STABILIZER_SCHEMA, make_outer_loop

pytestmark = [pytest.mark.dds, pytest.mark.slow]
GAINS = os.path.join(os.path.dirname(__file__), '..', 'ros2_ws', 'src', 'gimbal_control',
                     'config', 'gains_tuned.yaml')
X0 = (0.3, 1.2, 0.0, 0.0)
SHAKE = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                         frequency_hz=(1.0, 1.0, 1.0), phase_rad=(0.0, 1.0, 2.0))
DURATION_S = 1.0
INERTIA_SCALE = 1.3


def _outer_loop(truth, attitude='imu'):
    """The stabilizer node's outer loop: its schema's defaults, the URDF's joint limits."""
    limits = tuple(zip(truth.lower_limit_rad, truth.upper_limit_rad))
    return make_outer_loop(dict(STABILIZER_SCHEMA.defaults, **{'attitude.source': attitude}),
                           limits)


def _law(truth):
    return make_law('robust', truth.scaled_inertia(INERTIA_SCALE), load_gain_set('tuned'))


#: (t_s, topic, command of OuterLoop.apply, target): a joint slew, then a LOS slew.
COMMANDS = ((0.3, '/gimbal/joint_target', 'joint_target', (0.6, 1.4)),
            (0.6, '/los/target', 'los_target', (0.45, 1.05)))


def node_path(world: str, gravity: str = 'upright', attitude: str = 'imu',
              commands=()):
    """Joint states ``{step: (q, q_dot, effort)}`` of the three nodes in lockstep, the
    simulator on the world's parameter file (as ``run_stack.sh --world``); ``commands``
    (:data:`COMMANDS`) from a scenario commander, acting at their stamps."""
    probe = Probe()
    states = {}
    done = threading.Event()
    n = int(round(DURATION_S * 1000))

    def on_state(m):
        k = int(round((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) / 1e6))
        states[k] = (np.array(m.position), np.array(m.velocity), np.array(m.effort))
        if k >= n:
            done.set()

    probe.node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    sim_time = {'use_sim_time': True}
    nodes = [NodeProcess('gimbal_control', 'gimbal_controller_node',
                         dict(sim_time, reference_sync=True, controller='robust',
                              gravity_compensation=gravity,
                              **{'model.inertia_scale': INERTIA_SCALE}), params_file=GAINS),
             NodeProcess('los_stabilizer', 'los_stabilizer_node',
                         dict(sim_time, command_timing='at_stamp',
                              **{'attitude.source': attitude}))]
    try:
        if commands:
            # The first command goes out at sim time 0 (lead_s 0.5 s), the second at 0.1 s,
            # while the loop runs; the simulator starts only once the first is out (the
            # commander's start_gate: it is the 4th subscriber of the joint states).
            commander = NodeProcess('gimbal_analysis', 'scenario_commander', dict(
                sim_time, lead_s=0.5, min_command_subscribers=1,
                commands=[f'{t} {topic} {target[0]} {target[1]}'
                          for t, topic, _, target in commands]))
            nodes.insert(0, commander)
        nodes.append(NodeProcess('gimbal_sim', 'gimbal_sim_node', {
            'mode': 'lockstep', 'duration_s': DURATION_S, 'start_delay_s': 1.0,
            # The controller reads the IMU too when its gravity term comes from it.
            'min_subscribers': 3 + bool(commands),
            'min_imu_subscribers': 1 + (gravity != 'upright'),
            'initial_position_rad': list(X0[:2]), 'initial_velocity_rad_s': list(X0[2:]),
            'base_motion.profile': SHAKE.profile,
            'base_motion.amplitude_rad': list(SHAKE.amplitude_rad),
            'base_motion.frequency_hz': list(SHAKE.frequency_hz),
            'base_motion.phase_rad': list(SHAKE.phase_rad)}, params_file=world_file(world)))
        assert done.wait(180), 'stack did not finish: ' + nodes[-1].output()[-1500:]
        assert all(node.alive() for node in nodes[:-1]), [node.output()[-800:] for node in nodes]
    finally:
        for node in nodes:
            node.stop()
        probe.close()
    logs = nodes[-1].output()
    assert ' 0 lockstep timeouts' in logs, logs[-1500:]  # no step went without its torque
    stabilizer = nodes[-2].output()
    for t, _, command, _ in commands:   # each acted at its own step, none late or rejected
        assert f'at t={t:.6f} s' in stabilizer, stabilizer[-1500:]
    assert 'late so far' not in stabilizer and 'rejected' not in stabilizer, stabilizer[-1500:]
    return states


@pytest.mark.parametrize('world,gravity,attitude', [
    ('ideal', 'upright', 'imu'), ('realistic', 'upright', 'imu'),
    ('realistic', 'specific_force', 'imu'), ('realistic', 'upright', 'estimate')])
def test_nodes_python_loop_and_compiled_loop_give_one_trajectory(world, gravity, attitude):
    truth = load_params(None)
    cfg = world_config(world, SimulatorConfig(base_motion=SHAKE))
    # Python loop: the nodes' cores on the one wiring, the simulator node's default plant.
    outer = _outer_loop(truth, attitude)
    python = simulate(truth, _law(truth), outer, DURATION_S, x0=X0, base_motion=SHAKE,
                      plant_backend='closed_form', world=world, gravity_compensation=gravity)
    # Compiled loop: the LOS the outer loop held (set at its first IMU sample, from the first
    # measured joint angles).
    motion = BaseMotion(cfg.base_motion, truth.gravity_m_s2)
    first = ImuModel(cfg.imu, truth.gravity_m_s2).measure(0.0, motion(0.0))
    q_first = Encoder(cfg.encoder).measure(X0[:2], X0[2:], 1e-3)[0]
    probe_loop = _outer_loop(truth, attitude)
    rot_first = probe_loop.base_attitude(0.0, first.rotation_world_from_base,
                                         first.angular_velocity_rad_s, first.specific_force_m_s2)
    probe_loop.initialize(0.0, q_first, rot_first)
    u_w = probe_loop.los_target_world(0.0)
    np.testing.assert_allclose(u_w, outer.los_target_world(0.0), rtol=0, atol=0)
    compiled = simulate_los_hold(truth, _law(truth), motion,
                                 ImuModel(cfg.imu, truth.gravity_m_s2),
                                 outer.stabilizer.cfg, u_w, np.zeros(3), np.zeros(3),
                                 DURATION_S, x0=np.array(X0), initial_azimuth_rad=X0[0],
                                 encoder=cfg.encoder, gravity_compensation=gravity,
                                 attitude=outer.attitude.cfg,
                                 joint_world=JointWorld(truth, cfg.friction, cfg.cable, cfg.drive))
    for name in ('q_rad', 'qd_rad_s', 'q_ref_rad', 'qd_ref_rad_s', 'torque_nm'):
        np.testing.assert_allclose(getattr(compiled, name), getattr(python, name), rtol=0,
                                   atol=1e-9, err_msg=f'compiled vs python: {name}')
    # The nodes over DDS.
    states = node_path(world, gravity, attitude)
    n = len(python.t_s)
    assert sorted(states)[:n + 1] == list(range(n + 1)), 'a joint state is missing'
    q = np.array([states[k][0] for k in range(n)])
    qd = np.array([states[k][1] for k in range(n)])
    effort = np.array([states[k + 1][2] for k in range(n)])  # applied over step k
    # The joint states carry what the encoder measured (the Python loop records the truth):
    # the angles quantized, the rates the encoder's estimate (checked through the torque, which
    # the law computed from them).
    lsb = cfg.encoder.lsb_rad
    q_true = np.rint(python.q_rad / lsb) * lsb if lsb else python.q_rad
    np.testing.assert_allclose(q, q_true, rtol=0, atol=1e-9, err_msg='nodes vs python: q')
    if not lsb:
        np.testing.assert_allclose(qd, python.qd_rad_s, rtol=0, atol=1e-9,
                                   err_msg='nodes vs python: q_dot')
    np.testing.assert_allclose(effort, python.torque_nm, rtol=0, atol=1e-9,
                               err_msg='nodes vs python: torque')
    # Not a comparison of three motionless runs: the base shakes the joints.
    assert np.ptp(python.q_rad[:, 0]) > 0.01 and np.abs(python.torque_nm).max() > 0.01
    print(f'\nmax |q| difference: nodes {np.abs(q - python.q_rad).max():.2e} rad, compiled '
          f'{np.abs(compiled.q_rad - python.q_rad).max():.2e} rad over {n} steps')


def test_commands_act_at_their_stamps_on_the_nodes_as_in_the_python_loop():
    truth = load_params(None)
    outer = _outer_loop(truth)
    for t, _, command, target in COMMANDS:
        outer.schedule(t, command, target)
    python = simulate(truth, _law(truth), outer, DURATION_S, x0=X0, base_motion=SHAKE,
                      plant_backend='closed_form', world='ideal')
    assert [ev.t_s for ev in outer.command_events] == pytest.approx([0.3, 0.6], abs=1e-12)
    assert all(ev.error == '' for ev in outer.command_events)
    states = node_path('ideal', commands=COMMANDS)
    n = len(python.t_s)
    assert sorted(states)[:n + 1] == list(range(n + 1)), 'a joint state is missing'
    q = np.array([states[k][0] for k in range(n)])
    effort = np.array([states[k + 1][2] for k in range(n)])
    np.testing.assert_allclose(q, python.q_rad, rtol=0, atol=1e-9, err_msg='nodes vs python: q')
    np.testing.assert_allclose(effort, python.torque_nm, rtol=0, atol=1e-9,
                               err_msg='nodes vs python: torque')
    # The commands act at step 300 exactly: until then the reference is the uncommanded run's.
    held = simulate(truth, _law(truth), _outer_loop(truth), DURATION_S, x0=X0, base_motion=SHAKE,
                    plant_backend='closed_form', world='ideal')
    np.testing.assert_array_equal(python.q_ref_rad[:300], held.q_ref_rad[:300])
    assert np.abs(python.q_ref_rad[300:] - held.q_ref_rad[300:]).max() > 0.05
    print(f'\nmax |q| difference, nodes vs python with commands: '
          f'{np.abs(q - python.q_rad).max():.2e} rad over {n} steps')
