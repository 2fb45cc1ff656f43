"""The hardware's digital loop as systems of their own, usable with every plant.

Section 7's hand runs the controller at 1 kHz on joint angles read by encoders of 0.0167° and
drives geared DC motors that saturate. :func:`add_digital_loop` inserts, between any plant's
``finger_state`` / torque ports and the PinchController, the parts the scenario's ``digital``
section switches on (each one alone):

- sampling (``sample_period`` > 0): the controller's input is sampled every period (an
  :class:`EncoderSampler`, a discrete system) and its torque is latched by a Drake
  ``ZeroOrderHold`` of the same period, ``compute_delay`` after each sample (a read-compute-
  write cycle). Both run on their own clock, independent of the plant's step.
- quantisation (``encoder_resolution_deg`` > 0): each angle is rounded to a whole number of
  counts, q_Q = δ·round(q/δ). Table IV's 0.0167° is a 1000-line quadrature encoder on the
  motor shaft behind the 5.4:1 gear: 360° / (4 × 1000 × 5.4) = 0.0167°.
- velocity estimation (``velocity_estimate``): q̇ is not measured on the hardware; the sampler
  takes the backward difference of successive quantised angles, (q_k - q_{k-1}) / T, through a
  first-order low-pass v_k = a v_{k-1} + (1 - a)(q_k - q_{k-1}) / T, a = exp(-2π f_c T)
  (f_c = ``velocity_cutoff_hz``; one count per sample is 0.29 rad/s of raw difference at 1 kHz,
  the filter takes it to 0.08 rad/s at 50 Hz). Without it the controller gets the true q̇,
  sampled.
- noise (``noise_deg`` > 0): Gaussian noise of that standard deviation on each sampled angle,
  before quantisation, from a generator seeded with ``seed`` (the same run twice gives the
  same numbers).
- saturation (``torque_limit`` > 0): each joint torque is clipped to ±limit (Drake's
  ``Saturation``). Table IV reads "Maximum torque (Nm) 257" for a motor of 9550 rpm: 257 N m
  would be a ~257 kW motor, not one that fits a finger. Read as 257 mN m at the motor shaft,
  the joint gets 0.257 × 5.4 = 1.388 N m (gear losses not modelled), 14× the controller's
  torques of ~f_d × 0.1 m = 0.1 N m; the other readings: 25.7 mN m gives 0.139 N m (still
  above, barely), 2.57 mN m gives 0.014 N m (the controller could not hold the object).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import Adder, MatrixGain, Saturation, ZeroOrderHold

N_JOINTS = 6


def quantise(q: np.ndarray, resolution: float) -> np.ndarray:
    """Angles rounded to whole counts of `resolution` (rad); unchanged when it is 0."""
    if resolution <= 0:
        return np.asarray(q, dtype=float)
    return resolution * np.round(np.asarray(q) / resolution)


class EncoderSampler(LeafSystem):
    """finger_state [q (6), q̇ (6)] → what the controller reads (module docstring).

    Input port: finger_state (12), the plant's true joint state.
    Output port: measured (12), [q_measured, q̇_estimated].
    With a sample period the output is the discrete state [q_k, v_k], updated every period from
    t = 0 and set from the input when the Simulator initialises; without one it is memoryless
    (quantised angles, true velocities).
    """

    def __init__(self, sample_period: float = 0.0, resolution_deg: float = 0.0,
                 velocity_estimate: bool = False, cutoff_hz: float = 50.0,
                 noise_deg: float = 0.0, seed: int = 0):
        super().__init__()
        self.T = float(sample_period)
        self.res = math.radians(resolution_deg)
        self.estimate = bool(velocity_estimate)
        self.noise = math.radians(noise_deg)
        self.a = math.exp(-2 * math.pi * cutoff_hz * self.T) if self.T > 0 else 0.0
        self._rng = np.random.default_rng(seed)
        self._input = self.DeclareVectorInputPort("finger_state", 2 * N_JOINTS)
        if self.T > 0:
            self._state = self.DeclareDiscreteState(2 * N_JOINTS)
            self.DeclarePeriodicDiscreteUpdateEvent(self.T, 0.0, self._update)
            self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
            self.DeclareStateOutputPort("measured", self._state)
        else:
            self.DeclareVectorOutputPort("measured", 2 * N_JOINTS, self._calc_direct)

    def _initialize(self, context, discrete_state):
        discrete_state.set_value(self.first_sample(self._input.Eval(context)))

    def _update(self, context, discrete_state):
        old = context.get_discrete_state_vector().value()
        discrete_state.set_value(self.next_sample(self._input.Eval(context), old))

    def _read_state(self, x) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(x[:N_JOINTS], dtype=float)
        if self.noise > 0:
            q = q + self._rng.normal(0.0, self.noise, N_JOINTS)
        return quantise(q, self.res), np.asarray(x[N_JOINTS:], dtype=float)

    def first_sample(self, x) -> np.ndarray:
        """The sample [q_0, v_0] the discrete state starts from, for the true state x (12)
        (the Simulator's initialisation event; also used outside a diagram, by the LCM
        controller, drake_pinch.hardware.control)."""
        q, v = self._read_state(x)
        return np.concatenate([q, np.zeros(N_JOINTS) if self.estimate else v])

    def next_sample(self, x, old) -> np.ndarray:
        """The sample of one period later, for the true state x (12) and the previous sample
        `old` (12)."""
        q, v = self._read_state(x)
        if self.estimate:
            v = self.a * old[N_JOINTS:] + (1 - self.a) * (q - old[:N_JOINTS]) / self.T
        return np.concatenate([q, v])

    def _calc_direct(self, context, output: BasicVector):
        x = self._input.Eval(context)
        output.SetFromVector(np.concatenate([quantise(x[:N_JOINTS], self.res), x[N_JOINTS:]]))


def digital_active(digital) -> bool:
    d = digital
    return bool(d.sample_period > 0 or d.encoder_resolution_deg > 0 or d.torque_limit > 0)


def add_digital_loop(builder, scenario, finger_state_port, torque_port):
    """Inserts the parts of ``scenario.digital`` that are on.

    Args:
        builder: the DiagramBuilder holding both ports.
        scenario: a validated Scenario.
        finger_state_port: the plant's finger_state output port (12).
        torque_port: the controller's torque output port (6) that would feed the plant.

    Returns:
        (the port the controller's finger_state input reads, the port the plant's torque input
        reads); the two given ports unchanged when every part is off. The prototype's DC
        motors (``hand.drive.motor``, drake_pinch.drive) come last, after the saturation.
    """
    from .drive import add_motors, motor_active

    d = scenario.digital
    if not digital_active(d):
        if motor_active(scenario):
            return finger_state_port, add_motors(builder, scenario, finger_state_port,
                                                 torque_port)
        return finger_state_port, torque_port
    measured, applied = finger_state_port, torque_port
    if d.sample_period > 0 or d.encoder_resolution_deg > 0:
        sampler = builder.AddSystem(EncoderSampler(
            d.sample_period, d.encoder_resolution_deg, d.velocity_estimate,
            d.velocity_cutoff_hz, d.noise_deg, d.seed))
        sampler.set_name("encoders")
        builder.Connect(finger_state_port, sampler.get_input_port())
        measured = sampler.get_output_port()
    if d.sample_period > 0:
        hold = builder.AddSystem(ZeroOrderHold(d.sample_period, N_JOINTS, d.compute_delay))
        hold.set_name("torque_hold")
        builder.Connect(applied, hold.get_input_port())
        applied = hold.get_output_port()
    if d.torque_limit > 0:
        lim = np.full(N_JOINTS, d.torque_limit)
        sat = builder.AddSystem(Saturation(-lim, lim))
        sat.set_name("motor_saturation")
        builder.Connect(applied, sat.get_input_port())
        applied = sat.get_output_port()
    if motor_active(scenario):  # the prototype's DC motors (hand.drive.motor)
        applied = add_motors(builder, scenario, measured, applied)
    return measured, applied


def add_driver_damping(builder, finger_state_port, torque_port, k_v: float):
    """torque + (-k_v q̇), q̇ the plant's true joint velocities, continuously: a hand whose
    motor drivers damp the joints (drake-pinch hardware --damping hand). Returns the port of
    the sum (6). Direct feedthrough from finger_state: the plant's state outputs depend on its
    state only, so no algebraic loop."""
    gain = np.hstack([np.zeros((N_JOINTS, N_JOINTS)), -float(k_v) * np.eye(N_JOINTS)])
    damp = builder.AddSystem(MatrixGain(gain))
    damp.set_name("driver_damping")
    builder.Connect(finger_state_port, damp.get_input_port())
    add = builder.AddSystem(Adder(2, N_JOINTS))
    add.set_name("driver_torque")
    builder.Connect(torque_port, add.get_input_port(0))
    builder.Connect(damp.get_output_port(), add.get_input_port(1))
    return add.get_output_port()
