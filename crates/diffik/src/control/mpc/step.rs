//! One control step of the MPC: the QPs around the shifted plan (the band
//! solver, then the dense solver and its elastic mode when the rows
//! conflict), the one-step QP that leads out of a collision the plan cannot
//! leave, and the result built from the accepted plan.

use super::*;

impl MpcController {
    /// `iterations` QPs around `ubar` for the state in `last_*`; fills the
    /// plan and the result. `shifted`: `ubar` is the last step's plan
    /// shifted by a step (the first QP of a control step), not a plan of
    /// this step (a refinement).
    pub(super) fn run(&mut self, iterations: usize, analyse: bool, shifted: bool) -> Result<()> {
        let n = self.model.nv();
        let q0 = std::mem::take(&mut self.last_q);
        let mut out = self.run_at(&q0, iterations, analyse, shifted);
        let inside = self.fill.collision.as_ref().is_some_and(|c| c.starts_inside());
        let unsolved = self.result.status == ControlStatus::Infeasible || (self.capped && !self.solved);
        if out.is_ok() && unsolved && inside {
            // a start inside the safety distance whose way out cannot be planned (pairs pulling apart under the
            // linearisation, most often): the one-step QP's velocity dampers lead out instead
            out = self.escape_step(&q0);
        }
        self.last_q = q0;
        out?;
        self.prev.copy_from_slice(&self.plan.as_slice()[..n]);
        Ok(())
    }

    /// The first rates from the one-step QP on this step's tasks, limits
    /// (the first step's box) and collision limit, the obstacles where they
    /// are now; the status says infeasible (the plan gave way).
    fn escape_step(&mut self, q0: &[f64]) -> Result<()> {
        if self.escape.is_none() {
            let options = QpOptions {
                levels: vec![self.fill.tasks.clone()],
                limits: self.box_limits.clone(),
                damping: DEFAULT_QP_DAMPING,
                collision: self.fill.collision.as_ref().map(|c| c.limit.clone()),
            };
            self.escape = Some(Box::new(QpController::new(self.model.clone(), options)?));
        }
        let Some(qp) = self.escape.as_mut() else { return Ok(()) };
        if let (Some(rows), Some(to)) = (self.fill.collision.as_ref(), qp.collision_mut()) {
            for (i, o) in rows.limit.collision.obstacles().iter().enumerate() {
                to.set_obstacle_pose_at(i, o.pose)?;
            }
        }
        qp.set_target(self.fill.refs[0], Vector6::zeros());
        qp.set_previous_rates(&self.last_prev)?;
        let r = qp.solve(q0, self.dt)?;
        let n = self.model.nv();
        self.plan.rows_mut(0, n).copy_from(&r.q_dot);
        self.result.q_dot.copy_from(&r.q_dot);
        self.result.active.clear();
        self.result.active.extend_from_slice(&r.active);
        // the plan gave way: to its rows' conflict, or to the iteration cap
        self.result.status = if self.capped { ControlStatus::IterationLimit } else { ControlStatus::Infeasible };
        Ok(())
    }

    fn run_at(&mut self, q0: &[f64], iterations: usize, analyse: bool, shifted: bool) -> Result<()> {
        self.references(self.last_t)?;
        // the first step's box: speed and acceleration limits from the rates applied last
        self.bounds0.compute(&self.model, &self.box_limits, q0, &self.last_prev, self.dt);
        self.problem.set_box(&self.bounds0, &self.vmax);
        self.problem.set_position_rhs(&self.model, q0, &self.vmax);
        if let Some(rows) = self.fill.collision.as_mut() {
            rows.set_start(&self.model, q0)?;
        }
        let mut status = if self.bounds0.conflicts.is_empty() { ControlStatus::Ok } else { ControlStatus::Infeasible };
        let (mut solves, mut its) = (0, 0);
        let mut solved = false;
        self.banded = false;
        // the first QP starts from the shifted plan (warm) when there is one; later ones from a solution
        let mut warm = self.have_plan;
        let mut shifted = shifted && self.have_plan;
        self.capped = false;
        for _ in 0..iterations {
            let budget = self.max_iterations.saturating_sub(its);
            if self.stages.is_some() && budget == 0 {
                // the cap reached by earlier QPs of the step (SQP): their plan stands
                self.capped = true;
                status = ControlStatus::IterationLimit;
                break;
            }
            let mut min_d = f64::INFINITY;
            if let Some(st) = self.stages.as_mut() {
                let filled = st.fill(
                    self.fill.inputs(&self.model, &mut min_d),
                    q0,
                    &self.last_prev,
                    &self.ubar,
                    self.costs,
                    &self.bounds0,
                );
                filled?;
                self.min_distance = min_d;
                let ipm = st.solve(q0, &mut self.x, warm, shifted, budget);
                shifted = false;
                solves += 1;
                its += st.iterations();
                if ipm == IpmStatus::Solved && self.x.iter().all(|v| v.is_finite()) {
                    self.ubar.copy_from(&self.x);
                    solved = true;
                    self.banded = true;
                    warm = true;
                    continue;
                }
                // not solved (conflicting rows, most often): the dense solver and its elastic mode, when
                // small enough to answer in time and within the cap; else the clamped shifted plan below
                self.banded = false;
                if its >= self.max_iterations {
                    // the cap: the last iterate (clamped below) is the plan, unless a QP of the step was solved
                    if !solved && self.x.iter().all(|v| v.is_finite()) {
                        self.ubar.copy_from(&self.x);
                    }
                    self.capped = true;
                    status = ControlStatus::IterationLimit;
                    break;
                }
                if self.problem.g.len() + self.problem.c.nrows() > MAX_ELASTIC_SIZE {
                    status = if ipm == IpmStatus::Infeasible {
                        ControlStatus::Infeasible
                    } else {
                        ControlStatus::IterationLimit
                    };
                    break;
                }
                min_d = f64::INFINITY;
            }
            let filled = self.problem.fill(
                self.fill.inputs(&self.model, &mut min_d),
                q0,
                &self.last_prev,
                &self.ubar,
                self.costs,
            );
            filled?;
            self.min_distance = min_d;
            let p = &self.problem;
            let qp =
                QpProblem { h: &p.h, g: &p.g, lower: &p.lower, upper: &p.upper, c: &p.c, d: p.d.as_slice(), e: None };
            let (nn, rows) = (p.g.len(), self.solver_rows);
            let solver = self.solver.get_or_insert_with(|| Box::new(QpWorkspace::new(nn, rows, 0)));
            let mut sol = solver.solve(&qp, &mut self.x)?;
            solves += 1;
            its += sol.iterations;
            if sol.status == QpStatus::Infeasible && p.g.len() + p.c.nrows() <= MAX_ELASTIC_SIZE {
                // the rows conflict (braking too late for a limit, a collision): keep the box, break them least
                sol = solver.solve_elastic(&qp, ELASTIC_RHO, &mut self.x)?;
                solves += 1;
                its += sol.iterations;
                if sol.status == QpStatus::Solved {
                    status = ControlStatus::Infeasible;
                }
            }
            let finite = self.x.iter().all(|v| v.is_finite());
            match sol.status {
                QpStatus::Solved if finite => {
                    self.ubar.copy_from(&self.x);
                    solved = true;
                }
                QpStatus::IterationLimit | QpStatus::Solved => {
                    status = ControlStatus::IterationLimit;
                    break;
                }
                QpStatus::Infeasible => {
                    status = ControlStatus::Infeasible;
                    break;
                }
            }
        }
        if solved {
            self.plan.copy_from(&self.ubar);
        } else {
            // fallback: the plan linearised around (the shifted previous plan), clamped into the box,
            // the first step also into the position limits when the box allows it
            self.plan.copy_from(&self.ubar);
            self.problem.clamp(&mut self.plan, &self.model, q0, self.has_position);
        }
        self.have_plan = true;
        self.solved = solved;
        self.solves = solves;
        self.qp_iterations = its;
        self.finish(q0, status, solved, analyse)
    }

    fn finish(&mut self, q0: &[f64], status: ControlStatus, solved: bool, analyse: bool) -> Result<()> {
        let n = self.model.nv();
        // the applied rates within the first step's box to the last bit (the band solver's rates are
        // differences of its positions, rounded)
        for i in 0..n {
            self.plan[i] = self.plan[i].max(self.bounds0.lower[i]).min(self.bounds0.upper[i]);
        }
        // an acceleration limit that gave way is what the status reports, also at an iteration limit
        let status = if self.bounds0.conflicts.is_empty() { status } else { ControlStatus::Infeasible };
        let r = &mut self.result;
        r.q_dot.copy_from_slice(&self.plan.as_slice()[..n]);
        r.status = status;
        r.scale = 1.0;
        // lambda: the input cost weighs |u|^2 as lambda^2 weighs |q_dot|^2 in DLS
        r.damping = self.costs.input.sqrt();
        r.active.clear();
        let push = |r: &mut ControlResult, a: ActiveConstraint| {
            if !r.active.contains(&a) {
                r.active.push(a);
            }
        };
        if let (true, true, Some(st)) = (solved, self.banded, self.stages.as_ref()) {
            for a in st.active(&self.bounds0) {
                push(r, a);
            }
        } else if let (true, Some(solver)) = (solved, self.solver.as_ref()) {
            for (var, side, _) in solver.active_bounds() {
                let (k, joint) = (var / n, var % n);
                let a = if k == 0 {
                    self.bounds0.active(joint, side == Side::Upper)
                } else {
                    Some(ActiveConstraint { kind: ConstraintKind::Velocity, index: joint })
                };
                if let Some(a) = a {
                    push(r, a);
                }
            }
            for (row, _) in solver.active_rows() {
                if let Some(a) = self.problem.row_constraint(row) {
                    push(r, a);
                }
            }
        }
        for &joint in &self.bounds0.conflicts {
            let a = ActiveConstraint { kind: ConstraintKind::Acceleration, index: joint };
            if !r.active.contains(&a) {
                r.active.push(a);
            }
        }
        // the frame task's error at the measured q, to the reference now
        let pose = self.fill.refs[0];
        self.aim(pose);
        self.model.forward_kinematics(&mut self.fill.data, q0)?;
        let state = self.fill.tasks.iter().find_map(|t| match t {
            QpTask::Frame { task, .. } => {
                Some(task.state(self.model.frame_pose_unchecked(&self.fill.data, task.frame)))
            }
            _ => None,
        });
        if let Some(s) = state {
            self.result.pose = s.pose;
            self.result.error = s.error;
        }
        if analyse {
            self.model.jacobian_from_poses(&mut self.fill.data, self.frame, Reference::World);
            self.j0.copy_from(self.fill.data.jacobian());
            self.controlled.analyse(&self.j0, &mut self.result)?;
        }
        Ok(())
    }
}
