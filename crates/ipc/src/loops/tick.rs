//! The controller process's tick (DESIGN §8-9): the code [`run_controller`](super::run_controller)
//! runs for every state, public so that the counting-allocator test
//! (`tests/ipc_alloc.rs`) runs exactly it.

use std::time::Instant;

use crate::messages::{
    qp_status_code, source_code, AxisCommand, ControllerCommand, PlantState, COMMAND_FAILED, COMMAND_OK,
};
use poise_humanoid::LipmController;
use poise_mpc_core::{CommandSource, Measurement};
use poise_sim::lipm_fallback::PLAN_TICKS;

/// One control tick: every axis's MPC on the state's measurement, answered with
/// the state's run id and seq. Allocation-free.
pub fn tick(controller: &mut LipmController, state: &PlantState, received: Instant) -> ControllerCommand {
    let mut cmd = ControllerCommand {
        run_id: state.run_id,
        seq: state.seq,
        tick: state.tick,
        status: COMMAND_OK,
        axis_count: state.axis_count,
        ..ControllerCommand::default()
    };
    if state.axis_count as usize != controller.axis_count() {
        cmd.status = COMMAND_FAILED;
        return cmd;
    }
    let k = state.tick as usize;
    for (i, (a, out)) in state.axes().iter().zip(cmd.axes.iter_mut()).enumerate() {
        let m = Measurement {
            x: a.x,
            xd: a.xd,
            xdd: a.xdd,
            p: a.p,
        };
        match controller.step(i, k, &m) {
            Ok(c) => {
                *out = AxisCommand {
                    cop_rate: c.cop_rate_cmd,
                    u0: c.u0,
                    next_cop: c.next_cop,
                    solve_time_us: c.solve_time_us,
                    qp_status: qp_status_code(c.status),
                    source: source_code(c.source),
                    iterations: c.iterations,
                    ..AxisCommand::default()
                };
                // The plan the plant continues if this controller is lost; a hold has none.
                if c.source != CommandSource::Hold {
                    let plan = controller.predicted_cop(i);
                    let len = plan.len().min(PLAN_TICKS);
                    out.plan_cop[..len].copy_from_slice(&plan[..len]);
                    out.plan_len = len as u32;
                }
            }
            Err(_) => cmd.status = COMMAND_FAILED,
        }
    }
    cmd.compute_ns = received.elapsed().as_nanos() as u64;
    cmd
}
