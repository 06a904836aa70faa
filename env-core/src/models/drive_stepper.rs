//! Integration of the drive model over one control period: an exponential Runge–Kutta method.
//!
//! # Why an exponential integrator
//! The armature equations of (2.25) are stiff: `L/R` is 0.3 ms for the proposed robot, thirty
//! times shorter than the 10 ms control period, and may be a thousand times shorter. Explicit
//! RK4 at the control step diverges there (its stability interval ends at `hR/L ≈ 2.8`), and
//! enough substeps to keep it stable would cost most of the step budget.
//!
//! The stiffness sits entirely in a linear part. In the sum/difference variables of (2.33) the
//! dynamics split into two decoupled 2×2 linear systems, `(V, i_σ)` and `(Ω, i_δ)`, plus the
//! non-stiff inertial couplings `a m1 Ω²/m` and `−a m1 V Ω/J` and the kinematics (2.26). The
//! voltages are held constant over the control period (zero-order hold, as a PWM amplifier
//! driven by a sampled controller). So we use the fourth-order exponential time-differencing
//! scheme ETDRK4 of Cox and Matthews (J. Comput. Phys. 176, 2002): the linear part and the
//! constant voltages are propagated exactly through the matrix functions `e^{hA}`, `φ1`, `φ2`,
//! `φ3`, computed once per parameter set; only the slow nonlinear terms are sampled at the four
//! stages. For the kinematic rows (where `A = 0`) the scheme is classical RK4. Consequences:
//! * unconditionally stable in `L/R` (the linear part is exact for any `h`), and exact for
//!   straight motion at constant voltages;
//! * fourth order in the substep when `L/R` is not small against it, and at least second
//!   order (the stiff order of the Cox–Matthews scheme) when it is, at errors of ~1e-8 m
//!   over 0.4 s for the default robot with one 20 ms substep;
//! * cheap: a handful of 3×2 products per substep and no trigonometric call (the stage
//!   headings are small rotations of the cached `(sin ψ, cos ψ)`), and branch-free but for
//!   rare cases, so that [`DriveStepper::step_group`] runs it for eight robots at once on SIMD
//!   lanes with the same results bit for bit (see the `lanes` module).
//!
//! The number of substeps per control period is a config choice (`integrator.substeps`);
//! tests in `tests/` show the order of accuracy against a high-accuracy reference, finiteness
//! for `L/R` from 1e-4 s to 1 s under random saturated voltages, and millimetre agreement of
//! the closed-loop baseline over 10 s.

mod lanes;

pub use lanes::{GROUP, GroupPoses, Robots};

use super::{DriveInput, DriveParams, DriveState};
use crate::math::{Real, small_sin_cos};

/// A 3×3 block: (mechanical velocity, current, travelled distance or turned angle).
type M3 = [[Real; 3]; 3];
type V3 = [Real; 3];

/// The matrix functions of one linear block for the substep `h`.
///
/// A block is `(V, i_σ, ∫V dt)` or `(Ω, i_δ, ∫Ω dt)`: carrying the integral of the velocity in
/// the linear part makes the travelled distance and the heading exact through the fast current
/// transients that follow every voltage change, which a quadrature of stage values misses.
/// The integral never feeds back, so the third column of `e^{hA}` is `(0, 0, 1)` and that of
/// the `φ_k` never meets a non-zero input: only the first two columns are stored.
#[derive(Clone, Copy, Debug, PartialEq)]
struct BlockCoeffs {
    /// First two columns of `e^{hA/2}`.
    e_half: [[Real; 2]; 3],
    /// First column of `(h/2) φ1(hA/2)`: how a unit force in the mechanical row enters a
    /// half-step stage.
    p_half_col: V3,
    /// First two columns of `(h/2) φ1(hA/2)`, for the constant voltage forcing.
    p_half: [[Real; 2]; 3],
    /// First two columns of `e^{hA}`.
    e_full: [[Real; 2]; 3],
    /// First columns of `h(φ1 − 3φ2 + 4φ3)`, `h(2φ2 − 4φ3)`, `h(−φ2 + 4φ3)` at `hA`.
    f1_col: V3,
    f2_col: V3,
    f3_col: V3,
    /// First two columns of `h φ1(hA)`, for the constant voltage forcing over the substep.
    phi1_full: [[Real; 2]; 3],
}

/// `M f` for a force `f = (f0, f1, 0)` (the φ-functions).
#[inline(always)]
fn force(m: &[[Real; 2]; 3], f: [Real; 2]) -> V3 {
    [m[0][0] * f[0] + m[0][1] * f[1], m[1][0] * f[0] + m[1][1] * f[1], m[2][0] * f[0] + m[2][1] * f[1]]
}

/// A pair of values, one per block (σ, δ): the two blocks run the same operations on their
/// own coefficients, so every operation is written once on pairs, which the compiler turns
/// into two-lane SIMD.
type P = [Real; 2];
/// A block quantity with three rows, each a (σ, δ) pair.
type P3 = [P; 3];

#[inline(always)]
fn pmul(a: P, b: P) -> P {
    [a[0] * b[0], a[1] * b[1]]
}

#[inline(always)]
fn padd(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1]]
}

/// What a substep hands to the next: the block states, the position (m) and `(sin ψ, cos ψ)`.
#[derive(Clone, Copy)]
struct Carry {
    z: P3,
    x: Real,
    y: Real,
    sin_cos: (Real, Real),
}

/// What every substep of a control period shares.
struct Period {
    /// The constant voltage forcing over a half substep and over a substep.
    half: P3,
    full: P3,
    /// The coupling factors `(a m1/m, −a m1/J)`.
    cvy: P,
    /// `(sin ψ, cos ψ)` at the start of the period.
    sin_cos0: (Real, Real),
    /// The substep (s).
    h: Real,
}

/// The coefficients of both blocks interleaved by entry, for the paired stage arithmetic.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PairedCoeffs {
    e_half: [[P; 2]; 3],
    p_half_col: P3,
    e_full: [[P; 2]; 3],
    f1_col: P3,
    f2_col: P3,
    f3_col: P3,
}

impl PairedCoeffs {
    fn new(sg: &BlockCoeffs, dl: &BlockCoeffs) -> Self {
        let m = |a: &[[Real; 2]; 3], b: &[[Real; 2]; 3]| {
            let mut out = [[[0.0; 2]; 2]; 3];
            for r in 0..3 {
                for c in 0..2 {
                    out[r][c] = [a[r][c], b[r][c]];
                }
            }
            out
        };
        let v = |a: &V3, b: &V3| [[a[0], b[0]], [a[1], b[1]], [a[2], b[2]]];
        PairedCoeffs {
            e_half: m(&sg.e_half, &dl.e_half),
            p_half_col: v(&sg.p_half_col, &dl.p_half_col),
            e_full: m(&sg.e_full, &dl.e_full),
            f1_col: v(&sg.f1_col, &dl.f1_col),
            f2_col: v(&sg.f2_col, &dl.f2_col),
            f3_col: v(&sg.f3_col, &dl.f3_col),
        }
    }
}

/// `M z` of both blocks at once, for block matrices whose third column is `(0, 0, 1)` (the
/// exponentials).
#[inline(always)]
fn pprop(m: &[[P; 2]; 3], z: &P3) -> P3 {
    [
        padd(pmul(m[0][0], z[0]), pmul(m[0][1], z[1])),
        padd(pmul(m[1][0], z[0]), pmul(m[1][1], z[1])),
        padd(padd(pmul(m[2][0], z[0]), pmul(m[2][1], z[1])), z[2]),
    ]
}

/// `z + col · n + c` row by row, for both blocks.
#[inline(always)]
fn pstage(z: &P3, col: &P3, n: P, c: &P3) -> P3 {
    [
        padd(padd(z[0], pmul(col[0], n)), c[0]),
        padd(padd(z[1], pmul(col[1], n)), c[1]),
        padd(padd(z[2], pmul(col[2], n)), c[2]),
    ]
}

/// `[e^Z, φ1(Z), φ2(Z), φ3(Z)]` of a 3×3 matrix `Z`, `φ_k(Z) = Σ_j Z^j / (j + k)!`, by
/// scaling and squaring on the φ-functions themselves (Skaflestad and Wright, "The scaling and
/// modified squaring method for matrix functions related to the exponential", 2009): the
/// Taylor sums at `W = Z / 2^s` with `‖W‖∞ ≤ 1` (few doublings: each one compounds the
/// rounding of the last), then `s` doublings
/// `φ_k(2W) = 2^{-k} (e^W φ_k(W) + Σ_{j=1..k} φ_j(W) / (k − j)!)`. Robust for singular `Z`
/// (every block here is singular), unlike `Z^{-1}(e^Z − I)`. Twenty times cheaper than the
/// exponential of the augmented 12×12 matrix `[[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], 0]`
/// (whose first block row they are, the reference of the tests), which made a randomized
/// episode's reset (new drive parameters, new coefficients) cost 390k instructions.
fn phi_functions(z: M3) -> [M3; 4] {
    /// Taylor terms: `1 / 24! < 1e-23`, far below rounding at `‖W‖∞ ≤ 1`.
    const TERMS: usize = 24;
    let norm = z.iter().map(|row| row.iter().map(|x| x.abs()).sum::<Real>()).fold(0.0, Real::max);
    let mut s = 0u32;
    let mut scale = 1.0;
    while norm * scale > 1.0 && s < 1000 {
        s += 1;
        scale *= 0.5;
    }
    let w = m3_scale(&z, scale);
    // Horner from the top: φ_k(W) = c_k I + W (c_{k+1} I + W (c_{k+2} I + ...)), c_m = 1/m!.
    let mut inv_fact = [1.0; TERMS + 4];
    for m in 1..inv_fact.len() {
        inv_fact[m] = inv_fact[m - 1] / m as Real;
    }
    let mut phi = [[[0.0; 3]; 3]; 4];
    for (k, out) in phi.iter_mut().enumerate() {
        let mut acc = m3_identity(inv_fact[k + TERMS]);
        for j in (0..TERMS).rev() {
            acc = m3_mul(&w, &acc);
            for (i, row) in acc.iter_mut().enumerate() {
                row[i] += inv_fact[k + j];
            }
        }
        *out = acc;
    }
    for _ in 0..s {
        let [e, p1, p2, p3] = phi;
        let e_p1 = m3_mul(&e, &p1);
        let e_p2 = m3_mul(&e, &p2);
        let e_p3 = m3_mul(&e, &p3);
        let mut next = [m3_mul(&e, &e), [[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]];
        for i in 0..3 {
            for j in 0..3 {
                next[1][i][j] = 0.5 * (e_p1[i][j] + p1[i][j]);
                next[2][i][j] = 0.25 * (e_p2[i][j] + p1[i][j] + p2[i][j]);
                next[3][i][j] = 0.125 * (e_p3[i][j] + 0.5 * p1[i][j] + p2[i][j] + p3[i][j]);
            }
        }
        phi = next;
    }
    phi
}

fn m3_identity(d: Real) -> M3 {
    [[d, 0.0, 0.0], [0.0, d, 0.0], [0.0, 0.0, d]]
}

fn m3_scale(a: &M3, k: Real) -> M3 {
    a.map(|row| row.map(|x| x * k))
}

fn m3_mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]))
}

fn lin(terms: &[(M3, Real)], h: Real) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for (m, k) in terms {
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] += h * k * m[i][j];
            }
        }
    }
    out
}

impl BlockCoeffs {
    fn new(a: M3, h: Real) -> Self {
        let half: M3 = lin(&[(a, 1.0)], 0.5 * h);
        let full: M3 = lin(&[(a, 1.0)], h);
        let [e_half, phi1_half, _, _] = phi_functions(half);
        let [e_full, phi1, phi2, phi3] = phi_functions(full);
        let p_half = lin(&[(phi1_half, 1.0)], 0.5 * h);
        let f1 = lin(&[(phi1, 1.0), (phi2, -3.0), (phi3, 4.0)], h);
        let f2 = lin(&[(phi2, 2.0), (phi3, -4.0)], h);
        let f3 = lin(&[(phi2, -1.0), (phi3, 4.0)], h);
        let col = |m: M3| [m[0][0], m[1][0], m[2][0]];
        let two = |m: M3| [[m[0][0], m[0][1]], [m[1][0], m[1][1]], [m[2][0], m[2][1]]];
        debug_assert!(e_full[2][2] == 1.0 && e_full[0][2] == 0.0 && e_full[1][2] == 0.0);
        BlockCoeffs {
            e_half: two(e_half),
            p_half_col: col(p_half),
            p_half: two(p_half),
            e_full: two(e_full),
            f1_col: col(f1),
            f2_col: col(f2),
            f3_col: col(f3),
            phi1_full: two(lin(&[(phi1, 1.0)], h)),
        }
    }
}

/// What one control period did electrically, for energy accounting.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepElectrics {
    /// Charge through motor 1 (right) over the period, `∫ i1 dt` (C).
    pub charge_right: Real,
    /// Charge through motor 2 (left) over the period, `∫ i2 dt` (C).
    pub charge_left: Real,
    /// Electrical energy drawn from the battery, `U1 ∫i1 + U2 ∫i2` (J); negative when the
    /// motors regenerate.
    pub energy: Real,
}

/// Advances a [`DriveState`] by one control period with the voltages held constant.
///
/// Built once per parameter set (the matrix functions depend on the parameters and the
/// substep); stepping allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveStepper {
    params: DriveParams,
    period: Real,
    substeps: u32,
    h: Real,
    sigma: BlockCoeffs,
    delta: BlockCoeffs,
    paired: PairedCoeffs,
    /// Forcing per volt of `U_σ` (resp. `U_δ`) in the mechanical (reduced model) or current
    /// (full model) row.
    forcing: [Real; 2],
    coriolis_speed: Real,
    coriolis_yaw: Real,
    /// `1/R`, so that the per-period charge costs no division.
    inv_resistance: Real,
    /// `1/r`.
    inv_wheel_radius: Real,
    /// When set, steps with classical RK4 on [`derivative`](super::derivative) in this many
    /// substeps instead: the slow, high-accuracy reference.
    reference_substeps: Option<u32>,
}

impl DriveStepper {
    /// A stepper for control period `period` (s) split into `substeps` equal substeps.
    ///
    /// # Panics
    /// If `period` is not positive and finite or `substeps` is 0; configs are validated before.
    pub fn new(params: DriveParams, period: Real, substeps: u32) -> Self {
        assert!(period.is_finite() && period > 0.0 && substeps > 0);
        let p = &params;
        let h = period / substeps as Real;
        let (m, j) = (p.mass(), p.inertia());
        let (a_sigma, a_delta, forcing) = Self::linear_blocks(p);
        let (sigma, delta) = (BlockCoeffs::new(a_sigma, h), BlockCoeffs::new(a_delta, h));
        DriveStepper {
            params,
            period,
            substeps,
            h,
            sigma,
            delta,
            paired: PairedCoeffs::new(&sigma, &delta),
            forcing,
            coriolis_speed: p.platform_mass * p.com_offset / m,
            coriolis_yaw: -p.platform_mass * p.com_offset / j,
            inv_resistance: 1.0 / p.resistance,
            inv_wheel_radius: 1.0 / p.wheel_radius,
            reference_substeps: None,
        }
    }

    /// The linear parts `A` of the sum (σ) and difference (δ) blocks (rows: speed, current,
    /// integral; the reduced model's current row zero) and the blocks' voltage forcing.
    fn linear_blocks(p: &DriveParams) -> (M3, M3, [Real; 2]) {
        let (m, j) = (p.mass(), p.inertia());
        let (r, l) = (p.wheel_radius, p.half_track);
        let k = p.force_constant();
        let f = 2.0 * p.viscous_friction / (r * r);
        if p.reduced {
            let rr = p.resistance;
            (
                [[-(f + 2.0 * k * k / rr) / m, 0.0, 0.0], [0.0; 3], [1.0, 0.0, 0.0]],
                [[-(f + 2.0 * k * k / rr) * l * l / j, 0.0, 0.0], [0.0; 3], [1.0, 0.0, 0.0]],
                [k / (rr * m), k * l / (rr * j)],
            )
        } else {
            let (ll, rr) = (p.inductance, p.resistance);
            (
                [[-f / m, k / m, 0.0], [-2.0 * k / ll, -rr / ll, 0.0], [1.0, 0.0, 0.0]],
                [[-f * l * l / j, k * l / j, 0.0], [-2.0 * k * l / ll, -rr / ll, 0.0], [1.0, 0.0, 0.0]],
                [1.0 / ll, 1.0 / ll],
            )
        }
    }

    /// A reference stepper: classical RK4 on [`derivative`](super::derivative) with steps no
    /// longer than `max_step` (s). Slow (use a step well below `L/R`, e.g. `L/R / 50`), for
    /// checking the exponential integrator and for studies that want an independent method.
    pub fn reference(params: DriveParams, period: Real, max_step: Real) -> Self {
        assert!(max_step.is_finite() && max_step > 0.0);
        let k = (period / max_step).ceil().clamp(1.0, u32::MAX as Real) as u32;
        DriveStepper { reference_substeps: Some(k), ..Self::new(params, period, 1) }
    }

    /// Whether this is a reference (RK4) stepper.
    pub fn is_reference(&self) -> bool {
        self.reference_substeps.is_some()
    }

    /// The parameters this stepper integrates.
    pub fn params(&self) -> &DriveParams {
        &self.params
    }

    /// The control period (s).
    pub fn period(&self) -> Real {
        self.period
    }

    /// Substeps per control period.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Advances `s` by one control period at voltages `u` (saturated at ± the battery voltage).
    ///
    /// `sin_cos` must hold `(sin ψ, cos ψ)` of `s.heading` on entry and holds that of the new
    /// heading on return (rotated through the angle turned, not recomputed: callers cache it,
    /// since the sensors need it too; the rounding drift is ~1e-16 per period).
    #[inline]
    pub fn step(&self, s: &mut DriveState, sin_cos: &mut (Real, Real), u: DriveInput) -> StepElectrics {
        let p = &self.params;
        let u = u.saturated(p.battery_voltage);
        if let Some(k) = self.reference_substeps {
            let start = *s;
            let f =
                |y: &[Real; super::DRIVE_STATE_DIM]| super::derivative(p, &DriveState::from_array(*y), u).to_array();
            *s = DriveState::from_array(crate::analysis::rk4(f, s.to_array(), self.period / k as Real, k as usize));
            super::consistent_currents(p, s, u);
            *sin_cos = s.heading.sin_cos();
            return self.electrics(&start, s, u);
        }
        let u_sigma = u.voltage_right + u.voltage_left;
        let u_delta = u.voltage_right - u.voltage_left;
        // Where the voltage enters: the current row (full model) or the speed row (reduced).
        let row = if p.reduced { 0 } else { 1 };
        let mut force_sigma = [0.0; 2];
        let mut force_delta = [0.0; 2];
        force_sigma[row] = self.forcing[0] * u_sigma;
        force_delta[row] = self.forcing[1] * u_delta;
        let (sg, dl) = (&self.sigma, &self.delta);
        let half_s = force(&sg.p_half, force_sigma);
        let half_d = force(&dl.p_half, force_delta);
        let full_s = force(&sg.phi1_full, force_sigma);
        let full_d = force(&dl.phi1_full, force_delta);

        let start = *s;
        let h = self.h;
        let (cv, cy) = (self.coriolis_speed, self.coriolis_yaw);
        // Block states; the third entries are the distance travelled and the angle turned since
        // the start of the period, so that they stay small and exact.
        let zs = [s.speed, s.current_right + s.current_left, 0.0];
        let zd = [s.yaw_rate, s.current_right - s.current_left, 0.0];
        let period = Period {
            half: [[half_s[0], half_d[0]], [half_s[1], half_d[1]], [half_s[2], half_d[2]]],
            full: [[full_s[0], full_d[0]], [full_s[1], full_d[1]], [full_s[2], full_d[2]]],
            cvy: [cv, cy],
            sin_cos0: *sin_cos,
            h,
        };
        let start_carry =
            Carry { z: [[zs[0], zd[0]], [zs[1], zd[1]], [zs[2], zd[2]]], x: s.x, y: s.y, sin_cos: *sin_cos };
        // The usual single substep apart: no loop, so no coefficients hoisted out of one (to
        // the stack, for want of registers) that would run once.
        let Carry { z, x, y, sin_cos: (sn, cs) } = if self.substeps == 1 {
            self.substep(start_carry, &period)
        } else {
            (0..self.substeps).fold(start_carry, |c, _| self.substep(c, &period))
        };
        let zs = [z[0][0], z[1][0], z[2][0]];
        let zd = [z[0][1], z[1][1], z[2][1]];
        let (travel, turn) = (zs[2], zd[2]);
        let (l, inv_r) = (p.half_track, self.inv_wheel_radius);
        s.x = x;
        s.y = y;
        s.heading = start.heading + turn;
        *sin_cos = (sn, cs);
        s.speed = zs[0];
        s.yaw_rate = zd[0];
        s.wheel_angle_right = start.wheel_angle_right + (travel + l * turn) * inv_r;
        s.wheel_angle_left = start.wheel_angle_left + (travel - l * turn) * inv_r;
        if p.reduced {
            let (i1, i2) = super::drive::reduced_currents(p, s.speed, s.yaw_rate, u);
            s.current_right = i1;
            s.current_left = i2;
        } else {
            s.current_right = 0.5 * (zs[1] + zd[1]);
            s.current_left = 0.5 * (zs[1] - zd[1]);
        }
        self.electrics(&start, s, u)
    }

    /// One substep: ETDRK4 on both blocks and RK4 on the position (2.26).
    #[inline(always)]
    fn substep(&self, c: Carry, k: &Period) -> Carry {
        let pc = &self.paired;
        let (half, full, cvy, h) = (&k.half, &k.full, k.cvy, k.h);
        let (sn0, cs0) = k.sin_cos0;
        let rot = |d: Real| {
            let (sd, cd) = small_sin_cos(d);
            (sn0 * cd + cs0 * sd, cs0 * cd - sn0 * sd)
        };
        // The inertial couplings (a m1 Ω²/m, −a m1 V Ω/J) of both blocks: cvy · (Ω, V) · Ω.
        let coupling = |z: &P3| {
            let w = z[0][1];
            pmul(pmul(cvy, [w, z[0][0]]), [w, w])
        };
        let Carry { z, mut x, mut y, sin_cos: (sn, cs) } = c;
        let v_u = z[0][0];
        let n_u = coupling(&z);
        let e = pprop(&pc.e_half, &z);
        // Stages a, b, c.
        let z_a = pstage(&e, &pc.p_half_col, n_u, half);
        let n_a = coupling(&z_a);
        let z_b = pstage(&e, &pc.p_half_col, n_a, half);
        let n_b = coupling(&z_b);
        let n_bu = [2.0 * n_b[0] - n_u[0], 2.0 * n_b[1] - n_u[1]];
        let z_c = pstage(&pprop(&pc.e_half, &z_a), &pc.p_half_col, n_bu, half);
        let n_c = coupling(&z_c);
        // Combination.
        let ef = pprop(&pc.e_full, &z);
        let sab = padd(n_a, n_b);
        let mut z_n = [[0.0; 2]; 3];
        for r in 0..3 {
            z_n[r] = padd(
                padd(padd(padd(ef[r], pmul(pc.f1_col[r], n_u)), pmul(pc.f2_col[r], sab)), pmul(pc.f3_col[r], n_c)),
                full[r],
            );
        }
        // Position (2.26): RK4 on the stage values, with the stage headings of the blocks;
        // their sines and cosines by rotating the period's initial (sin, cos) through the
        // small angle turned so far.
        let (s_a, c_a) = rot(z_a[2][1]);
        let (s_b, c_b) = rot(z_b[2][1]);
        let (s_c, c_c) = rot(z_c[2][1]);
        let h6 = h * (1.0 / 6.0);
        x += h6 * (v_u * cs + 2.0 * (z_a[0][0] * c_a + z_b[0][0] * c_b) + z_c[0][0] * c_c);
        y += h6 * (v_u * sn + 2.0 * (z_a[0][0] * s_a + z_b[0][0] * s_b) + z_c[0][0] * s_c);
        Carry { z: z_n, x, y, sin_cos: rot(z_n[2][1]) }
    }

    /// Charges and energy over a period from its end states: the armature equation integrated
    /// over the period, `R ∫i dt = U T − nc Δφ − L Δi`, exact for any integrator.
    fn electrics(&self, start: &DriveState, s: &DriveState, u: DriveInput) -> StepElectrics {
        let p = &self.params;
        let nc = p.gear_ratio * p.motor_constant;
        let ind = if p.reduced { 0.0 } else { p.inductance };
        let q1 = (u.voltage_right * self.period
            - nc * (s.wheel_angle_right - start.wheel_angle_right)
            - ind * (s.current_right - start.current_right))
            * self.inv_resistance;
        let q2 = (u.voltage_left * self.period
            - nc * (s.wheel_angle_left - start.wheel_angle_left)
            - ind * (s.current_left - start.current_left))
            * self.inv_resistance;
        StepElectrics { charge_right: q1, charge_left: q2, energy: u.voltage_right * q1 + u.voltage_left * q2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SMatrix;

    /// The reference: the first block row of the exponential of the augmented 12×12 matrix
    /// (nalgebra's Padé scaling and squaring).
    fn phi_functions_augmented(z: M3) -> [M3; 4] {
        let mut aug = SMatrix::<Real, 12, 12>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                aug[(i, j)] = z[i][j];
            }
        }
        for k in 0..3 {
            for d in 0..3 {
                aug[(3 * k + d, 3 * k + 3 + d)] = 1.0;
            }
        }
        let ex = aug.exp();
        std::array::from_fn(|k| std::array::from_fn(|i| std::array::from_fn(|j| ex[(i, 3 * k + j)])))
    }

    /// Each φ_k against the augmented exponential, entry by entry relative to the block's
    /// largest entry, for the drive's blocks at control periods from 0.1 ms to 1 s (‖hA‖ from
    /// 0.02 to 3800) and for generic, nilpotent and zero matrices; and the scalar closed forms.
    #[test]
    fn phi_functions_agree_with_the_augmented_exponential() {
        let p = crate::models::DriveParams::default();
        let (sigma, delta, _) = DriveStepper::linear_blocks(&p);
        let mut cases: Vec<M3> = Vec::new();
        for a in [sigma, delta] {
            for h in [1e-4, 1e-3, 1e-2, 0.1, 1.0] {
                cases.push(lin(&[(a, 1.0)], h));
                cases.push(lin(&[(a, 1.0)], 0.5 * h));
            }
        }
        cases.push([[0.3, -1.2, 0.0], [2.0, -0.7, 0.0], [1.0, 0.5, 0.0]]);
        cases.push([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]);
        cases.push([[0.0; 3]; 3]);
        cases.push([[-40.0, 3.0, 0.0], [-2.0, -0.01, 0.0], [0.0, 1.0, 0.0]]);
        for z in cases {
            // The functions' condition grows with ‖Z‖ (the largest entry here; 3800 for the
            // full model's electrical block at h = 1 s): a few rounding units, plus 1e-16 ‖Z‖.
            let size = z.iter().flatten().fold(0.0 as Real, |m, x| m.max(x.abs()));
            let tol = 4.0 * Real::EPSILON + 1e-16 * size;
            let got = phi_functions(z);
            let want = phi_functions_augmented(z);
            for k in 0..4 {
                let big = want[k].iter().flatten().fold(0.0 as Real, |m, x| m.max(x.abs()));
                for i in 0..3 {
                    for j in 0..3 {
                        let err = (got[k][i][j] - want[k][i][j]).abs() / big;
                        assert!(
                            err <= tol,
                            "phi_{k}[{i}][{j}] of {z:?}: {} vs {} ({err:e} > {tol:e})",
                            got[k][i][j],
                            want[k][i][j]
                        );
                    }
                }
            }
        }
        // Scalar closed forms on a diagonal matrix: e^λ, (e^λ − 1)/λ, (e^λ − 1 − λ)/λ²,
        // (e^λ − 1 − λ − λ²/2)/λ³ (λ not small, where these are accurate).
        for lambda in [-50.0f64, -3.0, 2.5] {
            let got = phi_functions(m3_identity(lambda));
            let e = lambda.exp();
            let closed = [
                e,
                (e - 1.0) / lambda,
                (e - 1.0 - lambda) / lambda.powi(2),
                (e - 1.0 - lambda - lambda * lambda / 2.0) / lambda.powi(3),
            ];
            for k in 0..4 {
                assert!((got[k][0][0] - closed[k]).abs() <= 1e-13 * closed[k].abs(), "phi_{k}({lambda})");
                assert_eq!(got[k][0][1], 0.0);
            }
        }
    }
}
