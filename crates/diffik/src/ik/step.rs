//! The joint step of one iteration, for each [`IkMethod`], within the joint
//! limits.
//!
//! - **Levenberg-Marquardt** solves `(J^T J + lambda I) dq = J^T e` (J and e
//!   already scaled by the weights) as `dq = J^T (J J^T + lambda I)^-1 e`, a
//!   6 x 6 system whatever the number of joints. The damping is
//!   `lambda = mu * E + bias` with `E = e^T e / 2`: Sugihara's choice
//!   `lambda = E + bias` (T. Sugihara, "Solvability-unconcerned inverse
//!   kinematics by the Levenberg-Marquardt method", IEEE Transactions on
//!   Robotics 27(5):984-991, 2011) makes steps short far from the target and
//!   Gauss-Newton-fast near it; the factor `mu` grows as in Marquardt's
//!   method (D. W. Marquardt, SIAM J. Appl. Math. 11(2), 1963): a step that
//!   lowers `E` is accepted and keeps `mu`, one that does not is rejected and
//!   `mu` grows ([`next_mu`]). Since `lambda` already falls with `E`, a `mu`
//!   that also shrank on every accepted step left the first steps from a far
//!   start too long and the later ones too short: with the initial `mu` of
//!   0.1 ([`IkOptions::damping`]) and `mu` kept on acceptance, a solve takes
//!   13 % fewer iterations on the Panda, 15 % on the UR5 and 10 % on the
//!   iiwa14 than with `mu` from 1 halving on acceptance and growing eightfold
//!   on rejection (the benchmark of `examples/05_ik.rs`; the factors chosen
//!   over a grid of the three).
//! - **Newton-Raphson**, the loop of the lecture notes: `dq = J^+ e`, through
//!   `J J^T` when there are at least as many joints as selected task rows,
//!   else through `J^T J` (least squares).
//! - **Transpose**, gradient descent on `E`: `dq = alpha J^T e` with
//!   `alpha = <e, J J^T e> / |J J^T e|^2`, the step that minimises the
//!   linearised error along the gradient (Buss & Kim). No matrix is
//!   inverted, so it is cheap per step but converges linearly.
//!
//! Joint limits are an active set ([`active_set`]): a joint whose step would
//! cross its limit is fixed there, its motion moved to the right-hand side,
//! and the step solved again for the others, so that they make up for it in
//! the same step instead of stalling against it. Levenberg-Marquardt's step
//! starts from the last step's active set ([`warm_active_set`]): along a
//! limit the same joints stay held, and the first solve is the reduced one
//! (on the Panda 2.8 % fewer instructions and 0.7 % fewer iterations, the
//! same solves converging).

use nalgebra::{DVector, Matrix6xX, Vector6};

use super::limits::Bound;
use super::normal::{col6, column_space_step, downdate, gram, rhs, row_space_step, solve_row_space, Sym6};
use super::options::{IkMethod, IkOptions};
use super::task::{Evaluation, Task};

/// Levenberg-Marquardt: `mu` after an accepted step (kept).
const ACCEPT_FACTOR: f64 = 1.0;
/// Levenberg-Marquardt: `mu` after a rejected step.
const REJECT_FACTOR: f64 = 4.0;
/// Bounds of `mu`, so a long run of accepts or rejects cannot underflow or overflow it.
const MU_MIN: f64 = 1e-6;
const MU_MAX: f64 = 1e12;

/// Levenberg-Marquardt's damping factor `mu` after a step that was
/// `accepted` (it lowered the error energy) or not.
#[inline]
pub(crate) fn next_mu(mu: f64, accepted: bool) -> f64 {
    if accepted {
        (mu * ACCEPT_FACTOR).max(MU_MIN)
    } else {
        (mu * REJECT_FACTOR).min(MU_MAX)
    }
}

/// The buffers of the step, allocated once per workspace.
pub(crate) struct StepBuffers {
    /// Scaled Jacobian `sqrt(W) A J`.
    pub jac: Matrix6xX<f64>,
    /// `jac` with the columns of joints held at a limit zeroed.
    jac_held: Matrix6xX<f64>,
    /// `jac jac^T`, kept while the Jacobian is, so that rejected steps and
    /// re-solves only change its diagonal or take out a column.
    gram: Sym6,
    /// The step.
    pub dq: DVector<f64>,
    /// Secondary joint motion (limit avoidance, or the pull towards the start).
    z: DVector<f64>,
    /// Steps of the joints fixed at a limit in the active-set step.
    fixed: Vec<Option<f64>>,
    /// Whether the last row-space step held a joint (`fixed` is then its active set).
    held: bool,
}

impl StepBuffers {
    pub fn new(n: usize) -> Self {
        Self {
            jac: Matrix6xX::zeros(n),
            jac_held: Matrix6xX::zeros(n),
            gram: [[0.0; 6]; 6],
            dq: DVector::zeros(n),
            z: DVector::zeros(n),
            fixed: vec![None; n],
            held: false,
        }
    }
}

/// Where a step starts: the joint bounds, the configuration `q` and the
/// start of the search `anchor` (the pull of `prefer_nearest`).
#[derive(Clone, Copy)]
pub(crate) struct StepStart<'a> {
    pub bounds: &'a [Bound],
    pub q: &'a [f64],
    pub anchor: &'a [f64],
}

/// The step of one solve: its options and what it knows of the chain.
#[derive(Clone, Copy)]
pub(crate) struct Step<'a> {
    pub options: &'a IkOptions,
    /// Joints that move the placed frame.
    pub moving: usize,
    /// Whether any joint has limits that a step can run into.
    pub blocking: bool,
}

impl Step<'_> {
    /// Whether the method's step goes through `J J^T` (Levenberg-Marquardt,
    /// and Newton with at least as many joints as selected task components).
    #[inline]
    pub fn row_space(&self, task: &Task) -> bool {
        match self.options.method {
            IkMethod::LevenbergMarquardt => true,
            IkMethod::Newton => self.moving >= task.active,
            IkMethod::Transpose => false,
        }
    }

    /// Call after `buf.jac` changed: keeps what the steps reuse.
    #[inline]
    pub fn new_jacobian(&self, buf: &mut StepBuffers, task: &Task) {
        if self.row_space(task) {
            buf.gram = gram(&buf.jac);
        }
    }

    /// The method's step from `at.q` into `buf.dq`, with damping `lambda`
    /// (Levenberg-Marquardt), a secondary motion in the task's null space
    /// where there is one ([`Step::centring`]), and joints at their limits
    /// held by [`active_set`].
    #[inline]
    pub fn compute(&self, buf: &mut StepBuffers, at: StepStart<'_>, task: &Task, ev: &Evaluation, lambda: f64) {
        let StepStart { bounds, q, .. } = at;
        let secondary = self.centring(&mut buf.z, at, task, ev);
        let StepBuffers { jac, jac_held, gram, dq, z, fixed, held } = buf;
        if self.row_space(task) {
            let b = rhs(jac, &ev.e, secondary.then_some(&*z));
            if self.blocking && *held {
                let mut system = RowSpace { a: *gram, b, jac, z, secondary, lambda, selected: &task.selected };
                if warm_active_set(bounds, q, dq, fixed, &mut system) {
                    return;
                }
                // A held joint would move back inside: the step is solved afresh.
                self.centring(z, at, task, ev);
            }
            solve_row_space(gram, lambda, &task.selected, jac, &b, secondary.then_some(&*z), dq);
            *held = self.blocking && crosses(bounds, q, dq);
            if *held {
                let mut system = RowSpace { a: *gram, b, jac, z, secondary, lambda, selected: &task.selected };
                active_set(bounds, q, dq, fixed, &mut system);
            }
        } else {
            self.column_step(jac, task, &ev.e, secondary.then_some(&*z), dq);
            if self.blocking && crosses(bounds, q, dq) {
                jac_held.copy_from(jac);
                let mut system = Columns { step: *self, jac: jac_held, e: ev.e, task, z, secondary };
                active_set(bounds, q, dq, fixed, &mut system);
            }
        }
    }

    /// The step of the methods that do not go through the kept `J J^T`: the
    /// transpose, and Newton with fewer moving joints than task rows
    /// (Levenberg-Marquardt always takes the row-space route).
    #[inline]
    fn column_step(
        &self,
        jac: &Matrix6xX<f64>,
        task: &Task,
        e: &Vector6<f64>,
        secondary: Option<&DVector<f64>>,
        dq: &mut DVector<f64>,
    ) {
        match self.options.method {
            IkMethod::Transpose => transpose_step(jac, e, dq),
            IkMethod::Newton | IkMethod::LevenbergMarquardt => newton_step(task, jac, e, secondary, dq),
        }
    }

    /// The secondary motion `z`, in the task's null space: with
    /// `prefer_nearest`, towards the start of the search (so that a redundant
    /// arm converges near it); otherwise it pulls limited joints towards the
    /// middle of their range. Only where there is a null space, and
    /// `limit_avoidance > 0`. Returns whether there is one.
    #[inline]
    fn centring(&self, z: &mut DVector<f64>, at: StepStart<'_>, task: &Task, ev: &Evaluation) -> bool {
        let StepStart { bounds, q, anchor } = at;
        let o = self.options;
        // Fades out with the error, so that the last steps are pure task steps.
        let gain = o.limit_avoidance * (2.0 * ev.energy).sqrt().min(1.0);
        if gain <= 0.0 || self.moving <= task.active || o.method == IkMethod::Transpose {
            return false;
        }
        if o.prefer_nearest {
            for ((b, (&q, &a)), z) in bounds.iter().zip(q.iter().zip(anchor)).zip(z.as_mut_slice()) {
                *z = gain * b.difference(q, a);
            }
            return true;
        }
        if !self.blocking {
            return false;
        }
        for ((b, &q), z) in bounds.iter().zip(q).zip(z.as_mut_slice()) {
            *z = match b.centre {
                Some((mid, half)) => {
                    // Quadratic in the distance from the middle: weak in the
                    // middle of the range, strong near the limits.
                    let u = (q - mid) / half;
                    -gain * half * u * u.abs()
                }
                None => 0.0,
            };
        }
        true
    }
}

/// The undamped Newton step `J^+ e` of the scaled Jacobian `j`: through
/// `J J^T` when there are at least as many joints as selected task rows,
/// else through `J^T J` (least squares).
#[inline]
fn newton_step(
    task: &Task,
    j: &Matrix6xX<f64>,
    e: &Vector6<f64>,
    secondary: Option<&DVector<f64>>,
    dq: &mut DVector<f64>,
) {
    if j.ncols() >= task.active {
        row_space_step(j, e, 0.0, &task.selected, secondary, dq);
    } else {
        column_space_step(j, e, dq);
    }
}

/// The transpose step; zero when the gradient vanishes (a stationary point).
#[inline]
fn transpose_step(j: &Matrix6xX<f64>, e: &Vector6<f64>, dq: &mut DVector<f64>) {
    dq.gemv_tr(1.0, j, e, 0.0);
    let mut jg = Vector6::zeros();
    jg.gemv(1.0, j, dq, 0.0);
    let den = jg.norm_squared();
    let alpha = if den > 0.0 { e.dot(&jg) / den } else { 0.0 };
    *dq *= alpha;
}

/// Some joint's step would leave its limits.
#[inline]
fn crosses(bounds: &[Bound], q: &[f64], dq: &DVector<f64>) -> bool {
    bounds
        .iter()
        .zip(q.iter().zip(dq.as_slice()))
        .any(|(b, (&q, &d))| b.blocks() && !(b.lower..=b.upper).contains(&(q + d)))
}

/// A step's linear system, from which the active set takes joints out.
trait Reducible {
    /// Joint `i` is fixed, moving by `d`: its column leaves the system and
    /// its motion goes to the right-hand side.
    fn fix(&mut self, i: usize, d: f64);
    /// The step of the joints not fixed, into `dq`.
    fn solve(&mut self, dq: &mut DVector<f64>);
}

/// The active-set loop: each joint whose step `dq` from `q` would cross a
/// limit is fixed at that limit, the step is solved again for the others,
/// and so on until no free joint crosses (at most once per joint).
#[inline]
fn active_set(
    bounds: &[Bound],
    q: &[f64],
    dq: &mut DVector<f64>,
    fixed: &mut [Option<f64>],
    system: &mut impl Reducible,
) {
    fixed.fill(None);
    extend_active_set(bounds, q, dq, fixed, system);
}

/// The active set started from the last step's: a step along a limit
/// (most steps that meet one) holds the same joints as the step before, so
/// the joints the last step held that still sit at their limit are held
/// from the start and the first solve is already the reduced one. Each is
/// then checked: when its motion at the reduced solution (its row of `J^T y`
/// and its own secondary motion) points back inside the range, the guess
/// was wrong, and the function returns `false` with `fixed` cleared and
/// `system.z` changed (the caller solves afresh). It also returns `false`
/// when no joint is held. Otherwise `dq` is the step, with the other joints
/// that cross held as in [`active_set`].
#[inline]
fn warm_active_set(
    bounds: &[Bound],
    q: &[f64],
    dq: &mut DVector<f64>,
    fixed: &mut [Option<f64>],
    system: &mut RowSpace<'_>,
) -> bool {
    let mut any = false;
    for (i, ((b, &qi), f)) in bounds.iter().zip(q).zip(fixed.iter_mut()).enumerate() {
        let held = f.is_some() && b.blocks() && (qi <= b.lower || qi >= b.upper);
        *f = None;
        if held {
            // Its own secondary motion, kept for the check below (the fix drops it).
            let own = if system.secondary { system.z[i] } else { 0.0 };
            system.fix(i, 0.0);
            *f = Some(own);
            any = true;
        }
    }
    if !any {
        return false;
    }
    system.solve(dq);
    for (i, (b, &qi)) in bounds.iter().zip(q).enumerate() {
        if let Some(own) = fixed[i] {
            let motion = dq[i] + own;
            let outward = if qi >= b.upper { motion > 0.0 } else { motion < 0.0 };
            if !outward {
                fixed.fill(None);
                return false;
            }
            fixed[i] = Some(0.0);
            dq[i] = 0.0;
        }
    }
    extend_active_set(bounds, q, dq, fixed, system);
    true
}

/// [`active_set`] from the joints already in `fixed` (their steps in `dq`).
#[inline]
fn extend_active_set(
    bounds: &[Bound],
    q: &[f64],
    dq: &mut DVector<f64>,
    fixed: &mut [Option<f64>],
    system: &mut impl Reducible,
) {
    for _ in 0..bounds.len() {
        let mut changed = false;
        for (i, bound) in bounds.iter().enumerate() {
            if !bound.blocks() || fixed[i].is_some() {
                continue;
            }
            let target = q[i] + dq[i];
            if target < bound.lower || target > bound.upper {
                let d = target.clamp(bound.lower, bound.upper) - q[i];
                fixed[i] = Some(d);
                system.fix(i, d);
                changed = true;
            }
        }
        if !changed {
            break;
        }
        system.solve(dq);
        for (d, f) in dq.as_mut_slice().iter_mut().zip(fixed.iter()) {
            if let Some(v) = f {
                *d = *v;
            }
        }
    }
}

/// The row-space system `(A + D) y = b`, `dq = J^T y + z`: a fixed joint's
/// column is taken out of the kept Gram matrix `A` (a rank-one downdate).
struct RowSpace<'a> {
    a: Sym6,
    b: [f64; 6],
    jac: &'a Matrix6xX<f64>,
    z: &'a mut DVector<f64>,
    secondary: bool,
    lambda: f64,
    selected: &'a [bool; 6],
}

impl Reducible for RowSpace<'_> {
    #[inline]
    fn fix(&mut self, i: usize, d: f64) {
        let c = col6(&self.jac.as_slice()[6 * i..6 * i + 6]);
        downdate(&mut self.a, &c);
        // Its motion is given, and no longer its secondary motion.
        let shift = d - if self.secondary { self.z[i] } else { 0.0 };
        for (br, cr) in self.b.iter_mut().zip(c) {
            *br -= cr * shift;
        }
        self.z[i] = 0.0;
    }

    #[inline]
    fn solve(&mut self, dq: &mut DVector<f64>) {
        let z = self.secondary.then_some(&*self.z);
        solve_row_space(&self.a, self.lambda, self.selected, self.jac, &self.b, z, dq);
    }
}

/// The other methods' systems: a fixed joint's column of the Jacobian is zeroed.
struct Columns<'a> {
    step: Step<'a>,
    jac: &'a mut Matrix6xX<f64>,
    e: Vector6<f64>,
    task: &'a Task,
    z: &'a mut DVector<f64>,
    secondary: bool,
}

impl Reducible for Columns<'_> {
    #[inline]
    fn fix(&mut self, i: usize, d: f64) {
        let mut col = self.jac.column_mut(i);
        self.e -= &col * d;
        col.fill(0.0);
        self.z[i] = 0.0;
    }

    #[inline]
    fn solve(&mut self, dq: &mut DVector<f64>) {
        let z = self.secondary.then_some(&*self.z);
        self.step.column_step(self.jac, self.task, &self.e, z, dq);
    }
}
