//! The phases of one step, in order (see "How a step runs" in docs/model.md):
//!
//! 1. index the bodies where they are at the start of the step;
//! 2. sense, decide and plan every move from the start-of-step state (parallel);
//! 3. find the moves that conflict, apply the others and count their contacts from
//!    the clearances as planned (parallel);
//! 4. re-plan the conflicting robots one by one in robot order;
//! 5. recompute the clearances and contacts near re-planned robots: the robots are
//!    marked in phase 4, and each is redone in the next step's phase 2 (parallel),
//!    or, after the last step of a run of steps, in a pass of its own (parallel).
//!    Phase 2 reads no clearance or contact, and the next step's grid gives the
//!    same clearances (see [`Simulation::refresh_pending`]).

use super::Simulation;
use super::contacts::{CLEARANCE_HORIZON_M, update_contacts};
use super::motion::{Move, WorldView};
use super::parallel::par_zip3;
use super::sensing::{SenseCtx, with_ir_scratch};
use crate::geometry::Vec2;
use crate::simulation::{Contact, RobotState};

/// What the conflict pass finds for one robot: whether its planned move conflicts,
/// and its contact state before the step (to redo the contact update if its
/// clearance changes); once it has moved, the body grid's cell for the next step
/// ([`crate::bodies::Bodies::cell_for`], `u32::MAX` for none); and whether its
/// clearance and contact update are still to be redone (phase 5).
#[derive(Debug, Clone, Copy)]
pub(super) struct Outcome {
    conflict: bool,
    touching: bool,
    contacts: u64,
    cell: u32,
    redo: bool,
}

impl Default for Outcome {
    fn default() -> Self {
        Outcome { conflict: false, touching: false, contacts: 0, cell: u32::MAX, redo: false }
    }
}

impl Outcome {
    /// Redoes robot `i`'s clearance and contact update, from its contact state
    /// before the step, if it is marked to be redone.
    #[inline]
    fn redo(&self, view: &WorldView<'_>, i: usize, st: &mut RobotState) {
        if self.redo {
            st.touching = self.touching;
            st.contacts = self.contacts;
            update_contacts(st, view.clearance(i));
        }
    }
}

/// A conflicting robot to re-plan in phase 4, and its move if it was re-planned
/// ahead ([`Simulation::replan_ahead`]).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Replan {
    robot: u32,
    ahead: Option<Move>,
}

/// Fewest conflicting robots in a step for which some are re-planned ahead, in
/// parallel (fewer are re-planned in less time than a parallel phase costs).
const REPLAN_AHEAD_MIN: usize = 64;

impl Simulation {
    /// One step: the phases in order.
    pub(super) fn step_inner(&mut self) {
        let n = self.robots.len();
        let mut moves = std::mem::take(&mut self.moves);
        let mut conflict = std::mem::take(&mut self.conflict);
        moves.resize(n, Move::default());
        conflict.resize(n, Outcome::default());
        self.index_bodies(&conflict);
        self.sense_and_plan(&mut moves, &conflict);
        self.apply_unconflicted(&moves, &mut conflict);
        self.replan_conflicting(&moves, &mut conflict);
        self.moves = moves;
        self.conflict = conflict;
        self.steps += 1;
    }

    /// Phase 1: indexes the bodies where they are at the start of the step (and, when
    /// bodies reflect R&B signals, each one's close neighbours), in the cells the
    /// last step found for them as it moved them (`conflict`; none before the
    /// first step).
    fn index_bodies(&mut self, conflict: &[Outcome]) {
        let centres = self.poses.iter().map(|p| p.position());
        self.bodies.rebuild_moved(centres, conflict.iter().map(|o| o.cell));
        let rp = self.rab.params();
        if rp.enabled && rp.reflections && rp.body_reflectivity > 0.0 {
            self.bodies.index_close(crate::rab::CLOSE_M);
        }
    }

    /// Phase 2: senses, decides and plans every move, from the state at the start of the
    /// step (in parallel); first redoes the last step's phase 5 for the robots it
    /// marked (`last`: the last step's outcomes).
    fn sense_and_plan(&mut self, moves: &mut [Move], last: &[Outcome]) {
        let dt = self.dt_s;
        let ctx = SenseCtx {
            ir: &self.ir,
            rab: &self.rab,
            walls: &self.walls,
            bodies: &self.bodies,
            poses: &self.poses,
            dt,
            time_s: self.steps as f64 * dt,
            step: self.steps,
            wires: &self.wires,
        };
        // the agents and states are written beside a view of the rest: taken out
        // for the phase
        let (mut agents, mut states) = (std::mem::take(&mut self.agents), std::mem::take(&mut self.states));
        let view = self.view();
        let this = &view;
        let body_reach = self.ir.body_reach_m();
        par_zip3(&self.pool, self.threads, &mut agents, &mut states, moves, &|i, agent, state, m| {
            last[i].redo(this, i, state);
            // the heading's (sin, cos) as the last move computed them, if it did
            // and the heading is still that move's
            let kept = m.sin_cos_of(ctx.poses[i].theta);
            let (sin_cos, gathered) = ctx.sense_and_decide(i, agent, state, kept);
            let wheels = state.decision.wheels;
            // the bodies the IR sensors gathered hold every one this move can
            // touch if the robot's radius and longest move lie within their reach
            // (the move stays within `max_step_m` of the start)
            *m = if gathered && this.radii[i] + this.max_step_m <= body_reach {
                with_ir_scratch(|ir| this.plan_move_near(i, wheels, dt, sin_cos, Some(ir.bodies())))
            } else {
                this.plan_move_from(i, wheels, dt, sin_cos)
            };
        });
        self.agents = agents;
        self.states = states;
    }

    /// Phase 3: in one pass (in parallel): whether each planned move conflicts (a move
    /// stopped by another robot's start-of-step position is re-planned too: that
    /// robot may have moved away); each robot's clearance as if every move went as
    /// planned; and, for the robots without conflict, the move applied and the
    /// contact update. The pass reads planned moves only, never poses.
    fn apply_unconflicted(&mut self, planned: &[Move], conflict: &mut [Outcome]) {
        let view = WorldView {
            robots: &self.robots,
            walls: &self.walls,
            bodies: &self.bodies,
            poses: &[],
            radii: &self.radii,
            max_step_m: self.max_step_m,
        };
        let this = &view;
        par_zip3(&self.pool, self.threads, conflict, &mut self.poses, &mut self.states, &|i, o, pose, st| {
            let m = &planned[i];
            let blocked = matches!(m.blocked, Some(Contact::Robot(_)));
            let (met, clearance) = this.conflicts_and_clearance(i, planned, !blocked);
            let conflicts = blocked || met;
            *o = Outcome {
                conflict: conflicts,
                touching: st.touching,
                contacts: st.contacts,
                cell: u32::MAX,
                redo: false,
            };
            if !conflicts {
                m.apply_to(pose, st);
                update_contacts(st, clearance);
                o.cell = this.bodies.cell_for(pose.position()).unwrap_or(u32::MAX);
            }
        });
    }

    /// Phase 4: re-plans the conflicting robots one by one in index order against the
    /// positions so far, and marks for phase 5 each robot whose clearance, computed
    /// from the planned moves, could see one of them (a query reads the bodies
    /// whose start-of-step centres lie within its box, widened by the largest
    /// radius).
    ///
    /// With many conflicting robots, those whose moves no earlier conflicting robot
    /// can touch are re-planned first, in parallel ([`Replan`]); the loop then only
    /// applies their moves.
    fn replan_conflicting(&mut self, moves: &[Move], conflict: &mut [Outcome]) {
        let dt = self.dt_s;
        let mut replans = std::mem::take(&mut self.replans);
        replans.clear();
        // room for every robot once: a step with more conflicts than the steps
        // before must not allocate
        replans.reserve(conflict.len());
        replans.extend(
            conflict
                .iter()
                .enumerate()
                .filter(|(_, o)| o.conflict)
                .map(|(i, _)| Replan { robot: i as u32, ahead: None }),
        );
        if self.pool.is_some() && replans.len() >= REPLAN_AHEAD_MIN {
            self.replan_ahead(&mut replans, conflict);
        }
        let reach = CLEARANCE_HORIZON_M + 2.0 * self.bodies.max_radius() + 2.0 * self.max_step_m;
        let h = Vec2::new(reach, reach);
        for r in &replans {
            let i = r.robot as usize;
            let m = r.ahead.unwrap_or_else(|| self.view().plan_move(i, self.states[i].decision.wheels, dt));
            m.apply_to(&mut self.poses[i], &mut self.states[i]);
            conflict[i].cell = self.bodies.cell_for(self.poses[i].position()).unwrap_or(u32::MAX);
            conflict[i].redo = true;
            let from = moves[i].from;
            self.bodies.near(from - h, from + h, |k| conflict[k as usize].redo = true);
        }
        self.replans = replans;
    }

    /// Re-plans, in parallel, each conflicting robot whose move reads no earlier
    /// conflicting robot's position: the move phase 4 would plan, since phase 4
    /// moves only conflicting robots, and only earlier ones before this one.
    ///
    /// A move's contact queries read the robots whose start-of-step centres lie in
    /// boxes around the points of its arc (within the longest move of its start) and
    /// of its slide along a contact (within twice that), each widened by the
    /// robot's radius, the sub-step's length and the longest move: all within
    /// `radius + 5 max_step_m` of its start, with the largest radius the grid adds.
    fn replan_ahead(&self, replans: &mut [Replan], conflict: &[Outcome]) {
        let dt = self.dt_s;
        let view = self.view();
        let (bodies, poses, states, radii) = (&self.bodies, &self.poses, &self.states, &self.radii);
        let max_step = self.max_step_m;
        let mut units = vec![(); replans.len()];
        let mut more = vec![(); replans.len()];
        par_zip3(&self.pool, self.threads, replans, &mut units, &mut more, &|_, r, _, _| {
            let i = r.robot as usize;
            let reach = radii[i] + 5.0 * max_step;
            let start = poses[i].position();
            let mut alone = true;
            bodies.near(start - Vec2::new(reach, reach), start + Vec2::new(reach, reach), |j| {
                alone &= !((j as usize) < i && conflict[j as usize].conflict);
            });
            if alone {
                r.ahead = Some(view.plan_move(i, states[i].decision.wheels, dt));
            }
        });
    }

    /// Phase 5 for the robots the last step marked, if the next step's phase 2 is not
    /// going to do it (in parallel): recomputes their clearances and redoes their
    /// contact updates from the state before the step.
    ///
    /// A clearance reads the bodies within its horizon of the robot, and the query
    /// finds all of them in this step's grid (start-of-step centres, each within the
    /// longest move of where it is now) as in the next step's (the centres where
    /// they are now); the others do not lower it below the horizon it is capped at.
    /// So phase 2 may redo them on the next step's grid: the same clearances.
    pub(super) fn refresh_pending(&mut self) {
        // only phase 4 marks robots, and only near the robots it re-planned
        if self.replans.is_empty() {
            return;
        }
        let (mut conflict, mut states) =
            (std::mem::take(&mut self.conflict), std::mem::take(&mut self.states));
        let mut units = vec![(); conflict.len()];
        let view = self.view();
        let this = &view;
        par_zip3(&self.pool, self.threads, &mut states, &mut conflict, &mut units, &|i, st, o, _| {
            o.redo(this, i, st);
            o.redo = false;
        });
        self.conflict = conflict;
        self.states = states;
    }
}
