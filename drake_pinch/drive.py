"""The prototype hand's drive train: joint friction, reflected rotor inertia, DC motors.

``hand.drive`` (drake_pinch.scenario.Drive) switches each part on alone. The mechanical parts
are the plant's own (drake_pinch.backends.prototype builds them):

- viscous joint friction: Drake's joint damping, integrated implicitly by the discrete plant;
- Coulomb joint friction: one more actuator per joint, PD-controlled towards zero velocity
  (kp = 0, kd = τ_c / v_s) with the effort limit τ_c, so SAP solves the saturated viscous law
  τ = -clamp(kd q̇, ±τ_c) implicitly at the end of each step. An explicit smooth law
  (-τ_c tanh(q̇/v_s)) through the 1 ms loop would need v_s ≥ dt τ_c / (2 I) to be stable, ~0.1
  rad/s on the distal joint (I ≈ 1e-5 kg m²): too wide to hold a creep of 0.01 rad/s;
- reflected rotor inertia: the joint actuators' rotor inertia and gear ratio, which the plant
  adds (N² J) to the mass matrix's diagonal.

The electrical part is :class:`DcMotors`, between the digital loop's torque and the plant
(drake_pinch.digital.add_digital_loop): the commanded joint torque becomes a voltage that
saturates, and the delivered torque follows from the current. Its back-EMF term, linear in the
true joint speed, is applied implicitly by the plant as extra damping on the flexion joints'
actuators (:func:`back_emf_damping`); the system's torque output is the rest.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

N_JOINTS = 6


def motor_constants(motor) -> tuple[float, float]:
    """(k, R): the motor's torque constant = back-EMF constant (N m/A = V s/rad) from the
    no-load speed at the nominal voltage, and its armature resistance (Ω)."""
    omega0 = motor.no_load_speed_rpm * 2 * math.pi / 60
    return motor.nominal_voltage / omega0, motor.armature_resistance


def back_emf_damping(scenario) -> float:
    """N² k² / R (N m s/rad at the joint): the back-EMF's damping of a flexion joint when its
    motor is modelled (``hand.drive.motor.enabled``), else 0."""
    m = scenario.hand.drive.motor
    if not m.enabled:
        return 0.0
    k, R = motor_constants(m)
    return scenario.hand.gear_ratio**2 * k * k / R


def motor_active(scenario) -> bool:
    """Whether the run models the DC motors: ``hand.drive.motor.enabled`` on a plant that takes
    the ``hand`` section (BackendConfig.three_d); the planar plants ignore it."""
    from .backends import backend_config

    return (backend_config(scenario.simulation.backend).three_d
            and scenario.hand.drive.motor.enabled)


class DcMotors(LeafSystem):
    """Six armature-controlled DC motors behind a gear of ratio N (module docstring).

    Input ports: torque (6), the commanded joint torques; measured (12), what the controller
    reads [q, q̇] (the speed for the back-EMF compensation).
    Output ports: voltage (6), V = clip(R τ/(N k) + c k N q̇_measured, ±V_max), c = 1 with
    ``back_emf_compensation``; torque (6), N k V / R, the delivered joint torque without the
    back-EMF term -N² k² q̇ / R, which the plant applies implicitly (back_emf_damping).
    """

    def __init__(self, motor, gear_ratio: float):
        super().__init__()
        self.k, self.R = motor_constants(motor)
        self.N = float(gear_ratio)
        self.vmax = float(motor.voltage_limit)
        self.c = 1.0 if motor.back_emf_compensation else 0.0
        self._tau = self.DeclareVectorInputPort("torque", N_JOINTS)
        self._measured = self.DeclareVectorInputPort("measured", 2 * N_JOINTS)
        self.DeclareVectorOutputPort("voltage", N_JOINTS, self._calc_voltage)
        self.DeclareVectorOutputPort("torque", N_JOINTS, self._calc_torque)

    def _voltage(self, context) -> np.ndarray:
        tau = self._tau.Eval(context)
        v = self._measured.Eval(context)[N_JOINTS:]
        V = self.R * tau / (self.N * self.k) + self.c * self.k * self.N * v
        return np.clip(V, -self.vmax, self.vmax)

    def _calc_voltage(self, context, out: BasicVector):
        out.SetFromVector(self._voltage(context))

    def _calc_torque(self, context, out: BasicVector):
        out.SetFromVector(self.N * self.k * self._voltage(context) / self.R)


def add_motors(builder, scenario, measured_port, torque_port):
    """Inserts :class:`DcMotors` (named ``dc_motors``) after `torque_port`; returns the port
    the plant's torque input reads."""
    motors = builder.AddSystem(DcMotors(scenario.hand.drive.motor, scenario.hand.gear_ratio))
    motors.set_name("dc_motors")
    builder.Connect(torque_port, motors.GetInputPort("torque"))
    builder.Connect(measured_port, motors.GetInputPort("measured"))
    return motors.GetOutputPort("torque")
