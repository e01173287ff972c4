//! The message layouts documented in LAYOUT.md, field by field: a reader in
//! another language relies on these numbers, so any change must fail here first.

use std::mem::{align_of, offset_of, size_of};

use poise_ipc::*;

#[test]
fn plant_state_layout() {
    assert_eq!(size_of::<AxisState>(), 32);
    assert_eq!(
        [
            offset_of!(AxisState, x),
            offset_of!(AxisState, xd),
            offset_of!(AxisState, xdd),
            offset_of!(AxisState, p)
        ],
        [0, 8, 16, 24]
    );
    let offsets = [
        offset_of!(PlantState, run_id),
        offset_of!(PlantState, seq),
        offset_of!(PlantState, tick),
        offset_of!(PlantState, t),
        offset_of!(PlantState, sent_ns),
        offset_of!(PlantState, flags),
        offset_of!(PlantState, axis_count),
        offset_of!(PlantState, axes),
        offset_of!(PlantState, nq),
        offset_of!(PlantState, nv),
        offset_of!(PlantState, q),
        offset_of!(PlantState, v),
    ];
    assert_eq!(offsets, [0, 8, 16, 24, 32, 40, 44, 48, 112, 116, 120, 632]);
    assert_eq!(size_of::<PlantState>(), 1144);
    assert_eq!(align_of::<PlantState>(), 8);
}

#[test]
fn controller_command_layout() {
    let axis = [
        offset_of!(AxisCommand, cop_rate),
        offset_of!(AxisCommand, u0),
        offset_of!(AxisCommand, next_cop),
        offset_of!(AxisCommand, solve_time_us),
        offset_of!(AxisCommand, qp_status),
        offset_of!(AxisCommand, source),
        offset_of!(AxisCommand, iterations),
        offset_of!(AxisCommand, plan_len),
        offset_of!(AxisCommand, plan_cop),
    ];
    assert_eq!(axis, [0, 8, 16, 24, 32, 36, 40, 44, 48]);
    assert_eq!(size_of::<AxisCommand>(), 208);
    let offsets = [
        offset_of!(ControllerCommand, run_id),
        offset_of!(ControllerCommand, seq),
        offset_of!(ControllerCommand, tick),
        offset_of!(ControllerCommand, compute_ns),
        offset_of!(ControllerCommand, status),
        offset_of!(ControllerCommand, axis_count),
        offset_of!(ControllerCommand, axes),
        offset_of!(ControllerCommand, tau_count),
        offset_of!(ControllerCommand, _pad),
        offset_of!(ControllerCommand, tau),
    ];
    assert_eq!(offsets, [0, 8, 16, 24, 32, 36, 40, 456, 460, 464]);
    assert_eq!(size_of::<ControllerCommand>(), 976);
    assert_eq!(align_of::<ControllerCommand>(), 8);
}

#[test]
fn heartbeat_layout() {
    let offsets = [
        offset_of!(Heartbeat, role),
        offset_of!(Heartbeat, pid),
        offset_of!(Heartbeat, counter),
        offset_of!(Heartbeat, monotonic_ns),
        offset_of!(Heartbeat, last_seq),
    ];
    assert_eq!(offsets, [0, 4, 8, 16, 24]);
    assert_eq!(size_of::<Heartbeat>(), 32);
}

#[test]
fn type_names_are_stable() {
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: type_name only returns the derive's string.
    unsafe {
        assert_eq!(PlantState::type_name(), "poise::PlantState");
        assert_eq!(ControllerCommand::type_name(), "poise::ControllerCommand");
        assert_eq!(Heartbeat::type_name(), "poise::Heartbeat");
        assert_eq!(HumanoidState::type_name(), "poise::HumanoidState");
        assert_eq!(HumanoidCommand::type_name(), "poise::HumanoidCommand");
    }
}

#[test]
fn humanoid_state_layout() {
    let offsets = [
        offset_of!(HumanoidState, run_id),
        offset_of!(HumanoidState, seq),
        offset_of!(HumanoidState, tick),
        offset_of!(HumanoidState, t),
        offset_of!(HumanoidState, sent_ns),
        offset_of!(HumanoidState, flags),
        offset_of!(HumanoidState, nq),
        offset_of!(HumanoidState, nv),
        offset_of!(HumanoidState, na),
        offset_of!(HumanoidState, steps),
        offset_of!(HumanoidState, _pad),
        offset_of!(HumanoidState, step_length),
        offset_of!(HumanoidState, foot_wrenches),
        offset_of!(HumanoidState, q),
        offset_of!(HumanoidState, v),
        offset_of!(HumanoidState, standing),
    ];
    assert_eq!(
        offsets,
        [0, 8, 16, 24, 32, 40, 44, 48, 52, 56, 60, 64, 72, 168, 680, 1192]
    );
    assert_eq!(size_of::<HumanoidState>(), 1704);
    assert_eq!(align_of::<HumanoidState>(), 8);
    assert_eq!(STATE_HOLD, 8);
}

#[test]
fn humanoid_command_layout() {
    let offsets = [
        offset_of!(HumanoidCommand, run_id),
        offset_of!(HumanoidCommand, seq),
        offset_of!(HumanoidCommand, tick),
        offset_of!(HumanoidCommand, compute_ns),
        offset_of!(HumanoidCommand, status),
        offset_of!(HumanoidCommand, na),
        offset_of!(HumanoidCommand, flags),
        offset_of!(HumanoidCommand, _pad),
        offset_of!(HumanoidCommand, tau),
        offset_of!(HumanoidCommand, q_des),
        offset_of!(HumanoidCommand, v_des),
        offset_of!(HumanoidCommand, kp),
        offset_of!(HumanoidCommand, kd),
    ];
    assert_eq!(offsets, [0, 8, 16, 24, 32, 36, 40, 44, 48, 560, 1072, 1584, 2096]);
    assert_eq!(size_of::<HumanoidCommand>(), 2608);
    assert_eq!(align_of::<HumanoidCommand>(), 8);
    assert_eq!(
        [COMMAND_STANCE_LEFT, COMMAND_STANCE_RIGHT, COMMAND_WBC_UNSOLVED],
        [1, 2, 4]
    );
}
