//! The equations of motion of the plant (thesis eq. 2.1–2.16, corrected in docs/method.md §4):
//!
//! M(θ) θ̈ + V(θ, θ̇) + C θ̇ + K θ + D(θ̇) = [0, 0, T1, T2]ᵀ
//!
//! with θ = [θ1, θ2, θ3, θ4] (link 1, link 2 relative to link 1, motor 1, motor 2 relative
//! to link 1), its energy, and one RK4 step at constant torque. [`Plant`] evaluates all of
//! this on stack values only, for the simulation's inner loop.
//!
//! Coulomb friction D (docs/method.md §4, §6) is either Karnopp's stick–slip model (the default, no
//! smoothing constant: [`StickSlip`] holds which coordinates stick) or the smoothed sign
//! v / √(v² + v_s²).

use std::cell::Cell;

use nalgebra::{Matrix4, Vector4};

use super::params::{Friction, RobotParams};
use crate::limits::Valid;

/// The state [θ1..θ4, θ̇1..θ̇4] (rad, rad/s).
pub type State = [f64; 8];

/// The stick–slip state of the four coordinates under Karnopp friction (docs/method.md §6): which
/// stick (velocity exactly 0, held by static friction), and the direction each slipping one
/// moves in (its friction's sign while its velocity is 0, at breakaway). Unused by the
/// smoothed model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickSlip {
    stuck: [bool; 4],
    direction: [f64; 4],
}

impl StickSlip {
    /// The state of a robot at `x`: every coordinate at rest (velocity exactly 0) sticks.
    pub fn new(x: &State) -> Self {
        StickSlip {
            stuck: [0, 1, 2, 3].map(|i| x[4 + i] == 0.0),
            direction: [0, 1, 2, 3].map(|i| sign(x[4 + i])),
        }
    }

    /// Which coordinates stick.
    pub fn stuck(&self) -> [bool; 4] {
        self.stuck
    }
}

/// sgn(v), 0 at 0.
#[inline]
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The smoothed sign v / √(v² + v_s²) of the Coulomb terms (C∞, slope 1/v_s at 0); see
/// [`super::params::defaults::COULOMB_VELOCITY_SCALE`] for why an explicit integrator needs it.
#[inline]
pub fn smooth_sign(v: f64, scale: f64) -> f64 {
    v / (v * v + scale * scale).sqrt()
}

/// The plant of one robot, with its constant coefficients precomputed.
#[derive(Debug, Clone)]
pub struct Plant {
    p1: f64,
    p2: f64,
    p3: f64,
    m14: f64,
    m33: f64,
    m44: f64,
    /// m14² / m44, the motor 2 term of link 1's Schur complement.
    m14_schur: f64,
    c1: f64,
    c2: f64,
    c3: f64,
    c4: f64,
    c5: f64,
    c6: f64,
    k5: f64,
    k6: f64,
    d: [f64; 4],
    r: f64,
    friction: Friction,
    v_s: f64,
    /// The last θ2 whose sine and cosine were computed, and them: the forces are evaluated at
    /// an RK4 step's start state by the breakaway check and by k1 (at a control sample, by the
    /// sample's θ̈, which is the first step's k1), and the stop's M at the state the next step
    /// starts from, so each distinct θ2 is computed once (the same bits give the same values).
    trig: Cell<[f64; 3]>,
}

impl Plant {
    /// The plant of `robot` (full or reduced per `robot.model`: the reduced model drops
    /// m14, c5 and c6, thesis §2.2.2).
    pub fn new(robot: Valid<&RobotParams>) -> Self {
        let (c5, c6) = match robot.model {
            super::params::PlantModel::Full => (robot.c5, robot.c6),
            super::params::PlantModel::Reduced => (0.0, 0.0),
        };
        Plant {
            p1: robot.p1,
            p2: robot.p2,
            p3: robot.p3,
            m14: robot.m14(),
            m33: robot.m33(),
            m44: robot.m44(),
            m14_schur: robot.m14() * robot.m14() / robot.m44(),
            c1: robot.c1,
            c2: robot.c2,
            c3: robot.c3,
            c4: robot.c4,
            c5,
            c6,
            k5: robot.k5,
            k6: robot.k6,
            d: [robot.d1, robot.d2, robot.d3, robot.d4],
            r: robot.gear_ratio,
            friction: robot.friction,
            v_s: robot.coulomb_velocity_scale,
            trig: Cell::new([f64::NAN; 3]),
        }
    }

    /// (sin θ2, cos θ2), from the last computed when θ2 is the same value.
    #[inline]
    fn sin_cos(&self, theta2: f64) -> (f64, f64) {
        let [last, s, c] = self.trig.get();
        if last.to_bits() == theta2.to_bits() {
            return (s, c);
        }
        let (s, c) = theta2.sin_cos();
        self.trig.set([theta2, s, c]);
        (s, c)
    }

    /// M(θ2), docs/method.md §4 (thesis eq. 2.2–2.11).
    pub fn mass_matrix(&self, theta2: f64) -> Matrix4<f64> {
        let (m11, m12) = self.coupled_inertia(theta2);
        Matrix4::new(
            m11, m12, 0.0, self.m14, //
            m12, self.p2, 0.0, 0.0, //
            0.0, 0.0, self.m33, 0.0, //
            self.m14, 0.0, 0.0, self.m44,
        )
    }

    /// Viscous damping C (docs/method.md §4, C(3,3) sign corrected).
    pub fn damping_matrix(&self) -> Matrix4<f64> {
        let r = self.r;
        Matrix4::new(
            self.c1 + self.c5,
            0.0,
            -self.c5 / r,
            0.0,
            0.0,
            self.c2 + self.c6,
            0.0,
            -self.c6 / r,
            -self.c5 / r,
            0.0,
            self.c3 + self.c5 / (r * r),
            0.0,
            0.0,
            -self.c6 / r,
            0.0,
            self.c4 + self.c6 / (r * r),
        )
    }

    /// Stiffness K (docs/method.md §4, K(3,3) sign corrected).
    pub fn stiffness_matrix(&self) -> Matrix4<f64> {
        let r = self.r;
        Matrix4::new(
            self.k5,
            0.0,
            -self.k5 / r,
            0.0,
            0.0,
            self.k6,
            0.0,
            -self.k6 / r,
            -self.k5 / r,
            0.0,
            self.k5 / (r * r),
            0.0,
            0.0,
            -self.k6 / r,
            0.0,
            self.k6 / (r * r),
        )
    }

    /// The spring torques on the motors, K_S (θ_M / r² − θ_L / r) (rows 3–4 of K θ).
    #[inline]
    pub(crate) fn motor_spring_torque(&self, q: &[f64; 4]) -> [f64; 2] {
        let r = self.r;
        [
            self.k5 / r * (q[2] / r - q[0]),
            self.k6 / r * (q[3] / r - q[1]),
        ]
    }

    /// The generalized forces but Coulomb friction, T − V − C θ̇ − K θ (docs/method.md §4), and the
    /// configuration-dependent entries m11, m12 of M.
    #[inline]
    fn forces(&self, x: &State, torque: [f64; 2]) -> ([f64; 4], f64, f64) {
        let [q1, q2, q3, q4, w1, w2, w3, w4] = *x;
        let r = self.r;
        let (s, c) = self.sin_cos(q2);
        let m11 = self.p1 + self.p2 + 2.0 * self.p3 * c;
        let m12 = self.p2 + self.p3 * c;
        // V (thesis eq. 2.12).
        let v1 = -self.p3 * (2.0 * w1 * w2 + w2 * w2) * s;
        let v2 = self.p3 * w1 * w1 * s;
        // C θ̇ + K θ, row by row (docs/method.md §4).
        let spring1 = self.k5 * (q1 - q3 / r);
        let spring2 = self.k6 * (q2 - q4 / r);
        let f = [
            -v1 - (self.c1 + self.c5) * w1 - (-self.c5 / r) * w3 - spring1,
            -v2 - (self.c2 + self.c6) * w2 - (-self.c6 / r) * w4 - spring2,
            torque[0] - (-self.c5 / r) * w1 - (self.c3 + self.c5 / (r * r)) * w3 + spring1 / r,
            torque[1] - (-self.c6 / r) * w2 - (self.c4 + self.c6 / (r * r)) * w4 + spring2 / r,
        ];
        (f, m11, m12)
    }

    /// M z = f for the sparsity of docs/method.md §4 (θ3 decoupled, θ2 and θ4 coupled to θ1 only):
    /// exact elimination on θ1 through its Schur complement; no heap, no pivoting.
    #[inline]
    fn solve(&self, f: [f64; 4], m11: f64, m12: f64) -> [f64; 4] {
        let [f1, f2, f3, f4] = f;
        let a1 = (f1 - m12 * f2 / self.p2 - self.m14 * f4 / self.m44)
            / (m11 - m12 * m12 / self.p2 - self.m14_schur);
        [
            a1,
            (f2 - m12 * a1) / self.p2,
            f3 / self.m33,
            (f4 - self.m14 * a1) / self.m44,
        ]
    }

    /// Karnopp (docs/method.md §6): θ̈ with the stuck coordinates held (θ̈_i = 0), and the friction
    /// D_i that holds each of them (the other entries of the second array are 0). The
    /// slipping ones carry d_i times their direction of motion, which is fixed over an RK4
    /// step: a sign evaluated at each stage would let the stages straddle θ̇ = 0 and stall
    /// the velocity at ≈ h θ̈ / 2, never reaching the zero that makes it stick.
    /// Unknowns: θ̈_j for a slipping j, D_i for a stuck i; M_{:,slipping} θ̈ + D_stuck =
    /// f − D_slipping, solved by elimination ([`Plant::solve_stuck`]).
    fn stick_slip(&self, x: &State, torque: [f64; 2], s: &StickSlip) -> ([f64; 4], [f64; 4]) {
        let (mut f, m11, m12) = self.forces(x, torque);
        for (i, fi) in f.iter_mut().enumerate() {
            if !s.stuck[i] {
                *fi -= self.d[i] * s.direction[i];
            }
        }
        if !s.stuck.iter().any(|&b| b) {
            return (self.solve(f, m11, m12), [0.0; 4]);
        }
        self.solve_stuck(f, m11, m12, s.stuck)
    }

    /// M z = f with the stuck coordinates' accelerations fixed at 0 and their holding forces
    /// unknown, by the sparsity of docs/method.md §4 (θ3 decoupled; θ2, θ4 coupled to θ1 only): the
    /// Schur complement on θ1 over the slipping ones among θ2, θ4, then each stuck
    /// coordinate's row gives its force. Returns (θ̈, holding forces).
    #[inline]
    pub fn solve_stuck(
        &self,
        f: [f64; 4],
        m11: f64,
        m12: f64,
        stuck: [bool; 4],
    ) -> ([f64; 4], [f64; 4]) {
        let (mut a, mut hold) = ([0.0; 4], [0.0; 4]);
        // Link 1, eliminating the slipping link 2 and motor 2 (motor 1 is decoupled).
        if !stuck[0] {
            let (mut num, mut den) = (f[0], m11);
            if !stuck[1] {
                num -= m12 * f[1] / self.p2;
                den -= m12 * m12 / self.p2;
            }
            if !stuck[3] {
                num -= self.m14 * f[3] / self.m44;
                den -= self.m14_schur;
            }
            a[0] = num / den;
        }
        let coupled = [(1, m12, self.p2), (3, self.m14, self.m44)];
        for (i, m_i0, m_ii) in coupled {
            let rest = f[i] - m_i0 * a[0];
            if stuck[i] {
                hold[i] = rest;
            } else {
                a[i] = rest / m_ii;
            }
        }
        if stuck[2] {
            hold[2] = f[2];
        } else {
            a[2] = f[2] / self.m33;
        }
        if stuck[0] {
            hold[0] = f[0] - m12 * a[1] - self.m14 * a[3];
        }
        (a, hold)
    }

    /// θ̈ for the state `x` under motor torques `torque` (N m): M⁻¹ (T − V − C θ̇ − K θ − D),
    /// with the Coulomb terms D of `robot.friction` (`stick_slip` for Karnopp; unused by the
    /// smoothed sign).
    #[inline]
    pub fn acceleration(&self, x: &State, stick_slip: &StickSlip, torque: [f64; 2]) -> [f64; 4] {
        match self.friction {
            Friction::Karnopp => self.stick_slip(x, torque, stick_slip).0,
            Friction::Smoothed => {
                let (mut f, m11, m12) = self.forces(x, torque);
                for (i, fi) in f.iter_mut().enumerate() {
                    *fi -= self.d[i] * smooth_sign(x[4 + i], self.v_s);
                }
                self.solve(f, m11, m12)
            }
        }
    }

    /// ẋ = [θ̇, θ̈].
    #[inline]
    fn derivative(&self, x: &State, stick_slip: &StickSlip, torque: [f64; 2]) -> State {
        let a = self.acceleration(x, stick_slip, torque);
        [x[4], x[5], x[6], x[7], a[0], a[1], a[2], a[3]]
    }

    /// One classical RK4 step of length `h` at constant (zero-order-held) torque.
    ///
    /// Karnopp friction (docs/method.md §6) around it: before the step, a stuck coordinate whose
    /// holding friction would exceed its Coulomb level d_i breaks away (the most overloaded
    /// first, since the coordinates are coupled through M), moving the way the force pushes;
    /// the step then runs with that set held; after it, a slipping coordinate whose velocity
    /// reached or crossed 0 stops (θ̇_i = 0) and sticks, to break away again at the next
    /// step if the force exceeds d_i (a reversal). The stop and the breakaway fall on step
    /// boundaries: an O(h) error that halving the step shows (docs/validation.md).
    #[inline]
    pub fn rk4_step(&self, x: &mut State, stick_slip: &mut StickSlip, torque: [f64; 2], h: f64) {
        self.break_away(x, stick_slip, torque);
        self.integrate(x, stick_slip, torque, h);
        if self.friction == Friction::Karnopp {
            self.stop(x, stick_slip);
        }
    }

    /// [`Plant::rk4_step`] from a state whose breakaway is done and whose θ̈ under `torque`
    /// is `a` (the simulation's control sample has both): the step without evaluating them
    /// again.
    #[inline]
    pub(crate) fn rk4_step_from(
        &self,
        x: &mut State,
        stick_slip: &mut StickSlip,
        torque: [f64; 2],
        h: f64,
        a: [f64; 4],
    ) {
        let k1 = [x[4], x[5], x[6], x[7], a[0], a[1], a[2], a[3]];
        self.integrate_from(x, stick_slip, torque, h, k1);
        if self.friction == Friction::Karnopp {
            self.stop(x, stick_slip);
        }
    }

    /// The RK4 step itself, with the stuck set of `stick_slip` held.
    #[inline]
    pub fn integrate(&self, x: &mut State, stick_slip: &StickSlip, torque: [f64; 2], h: f64) {
        let k1 = self.derivative(x, stick_slip, torque);
        self.integrate_from(x, stick_slip, torque, h, k1);
    }

    /// [`Plant::integrate`] with its first stage `k1` = ẋ at `x` given.
    #[inline]
    fn integrate_from(
        &self,
        x: &mut State,
        stick_slip: &StickSlip,
        torque: [f64; 2],
        h: f64,
        k1: State,
    ) {
        let add = |x: &State, k: &State, f: f64| -> State {
            let mut y = *x;
            for i in 0..8 {
                y[i] += f * k[i];
            }
            y
        };
        let s = stick_slip;
        let k2 = self.derivative(&add(x, &k1, 0.5 * h), s, torque);
        let k3 = self.derivative(&add(x, &k2, 0.5 * h), s, torque);
        let k4 = self.derivative(&add(x, &k3, h), s, torque);
        for i in 0..8 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
    }

    /// Karnopp's stop after a step (docs/validation.md §2): every slipping coordinate whose
    /// velocity reached or crossed 0 sticks, and the velocities of all the stuck ones are
    /// removed by an impulse through the coupled M: θ̇⁺ minimises ½ (θ̇⁺ − θ̇)ᵀ M (θ̇⁺ − θ̇)
    /// with θ̇⁺_i = 0 on the stuck set S, i.e. M θ̇⁺ = M θ̇ − Σ_{i∈S} λ_i e_i (an impulse on
    /// the stuck coordinates only; the slipping rows keep their momentum (M θ̇)_j). It is the
    /// M-orthogonal projection onto {θ̇_S = 0}, so the kinetic energy falls by
    /// ½ (θ̇ − θ̇⁺)ᵀ M (θ̇ − θ̇⁺) ≥ 0: a stop never adds energy (setting θ̇_i = 0 alone would,
    /// where M couples i to a coordinate moving the other way). The impulse moves the coupled
    /// slipping coordinates too; one of them that it brings to or past 0 sticks as well, and
    /// the projection is repeated on the larger set (projections onto nested sets compose to
    /// the last). Returns the kinetic energy removed (J, 0 when nothing stops).
    pub fn stop(&self, x: &mut State, stick_slip: &mut StickSlip) -> f64 {
        // The kinetic energy before the first projection, if there is one.
        let mut before = None;
        for _ in 0..4 {
            let mut new = false;
            for i in 0..4 {
                if stick_slip.stuck[i] || self.d[i] == 0.0 {
                    continue;
                }
                if x[4 + i] * stick_slip.direction[i] <= 0.0 {
                    stick_slip.stuck[i] = true;
                    new = true;
                }
            }
            if !new {
                break;
            }
            before.get_or_insert_with(|| self.kinetic_energy(x));
            let w = [x[4], x[5], x[6], x[7]];
            let (m11, m12) = self.coupled_inertia(x[1]);
            let momentum = [
                m11 * w[0] + m12 * w[1] + self.m14 * w[3],
                m12 * w[0] + self.p2 * w[1],
                self.m33 * w[2],
                self.m14 * w[0] + self.m44 * w[3],
            ];
            let (projected, _) = self.solve_stuck(momentum, m11, m12, stick_slip.stuck);
            x[4..].copy_from_slice(&projected);
        }
        for i in 0..4 {
            if !stick_slip.stuck[i] {
                stick_slip.direction[i] = sign(x[4 + i]);
            }
        }
        before.map_or(0.0, |e| e - self.kinetic_energy(x))
    }

    /// m11, m12 of M(θ2) (thesis eq. 2.2–2.11).
    #[inline]
    fn coupled_inertia(&self, theta2: f64) -> (f64, f64) {
        let (_, c) = self.sin_cos(theta2);
        (self.p1 + self.p2 + 2.0 * self.p3 * c, self.p2 + self.p3 * c)
    }

    /// ½ θ̇ᵀ M θ̇ (J).
    pub fn kinetic_energy(&self, x: &State) -> f64 {
        let w = Vector4::new(x[4], x[5], x[6], x[7]);
        0.5 * w.dot(&(self.mass_matrix(x[1]) * w))
    }

    /// Karnopp: release the stuck coordinates that static friction (at the Coulomb level)
    /// cannot hold under `torque`, one at a time, the most overloaded first (nothing to do
    /// for the smoothed model or when nothing sticks).
    #[inline]
    pub fn break_away(&self, x: &State, s: &mut StickSlip, torque: [f64; 2]) {
        if self.friction != Friction::Karnopp || !s.stuck.iter().any(|&b| b) {
            return;
        }
        for _ in 0..4 {
            let (_, hold) = self.stick_slip(x, torque, s);
            let mut worst: Option<(usize, f64)> = None;
            for (i, held) in hold.iter().enumerate() {
                if !s.stuck[i] {
                    continue;
                }
                let overload = if self.d[i] > 0.0 {
                    held.abs() / self.d[i]
                } else {
                    f64::INFINITY
                };
                if overload > 1.0 && worst.is_none_or(|(_, w)| overload > w) {
                    worst = Some((i, overload));
                }
            }
            let Some((i, _)) = worst else {
                return;
            };
            s.stuck[i] = false;
            s.direction[i] = sign(hold[i]);
        }
    }

    /// Kinetic plus spring energy ½ θ̇ᵀ M θ̇ + ½ θᵀ K θ (J): conserved without friction,
    /// damping and torque, non-increasing with friction and damping.
    pub fn energy(&self, x: &State) -> f64 {
        let q = Vector4::new(x[0], x[1], x[2], x[3]);
        let w = Vector4::new(x[4], x[5], x[6], x[7]);
        0.5 * w.dot(&(self.mass_matrix(x[1]) * w)) + 0.5 * q.dot(&(self.stiffness_matrix() * q))
    }

    /// Rows 3–4 of C times θ̇: the motors' viscous torques (C_H θ̇ of thesis eq. 2.31).
    #[inline]
    pub(crate) fn motor_viscous_torque(&self, w: &[f64; 4]) -> [f64; 2] {
        let r = self.r;
        [
            -self.c5 / r * w[0] + (self.c3 + self.c5 / (r * r)) * w[2],
            -self.c6 / r * w[1] + (self.c4 + self.c6 / (r * r)) * w[3],
        ]
    }

    /// The motors' Coulomb torques D_M = [d3 sgn θ̇3, d4 sgn θ̇4] of thesis eq. 2.31, for the
    /// controller's model: the true sign (0 at 0) with Karnopp friction, the smoothed sign
    /// with the smoothed model.
    #[inline]
    pub(crate) fn motor_coulomb_torque(&self, w: &[f64; 4]) -> [f64; 2] {
        let sgn = |v: f64| match self.friction {
            Friction::Karnopp => sign(v),
            Friction::Smoothed => smooth_sign(v, self.v_s),
        };
        [self.d[2] * sgn(w[2]), self.d[3] * sgn(w[3])]
    }

    /// M3 = diag(m33, m44).
    pub(crate) fn motor_inertia(&self) -> [f64; 2] {
        [self.m33, self.m44]
    }

    /// The largest local damping rate d_i (M⁻¹)_ii / v_s of the smoothed Coulomb terms
    /// (1/s) over θ2: the stiffest term an explicit step has to resolve (0 for Karnopp,
    /// which has no such term).
    pub(crate) fn coulomb_stiffness(&self) -> f64 {
        let mut worst: f64 = 0.0;
        if self.friction == Friction::Karnopp {
            return worst;
        }
        for j in 0..=32 {
            let theta2 = std::f64::consts::PI * j as f64 / 32.0;
            if let Some(inv) = self.mass_matrix(theta2).try_inverse() {
                for i in 0..4 {
                    worst = worst.max(self.d[i] * inv[(i, i)] / self.v_s);
                }
            }
        }
        worst
    }
}
