//! Every `exo` decoder fed its own valid encoding, cut short at every length and with
//! every single bit flipped: a prefix is `Truncated`, a flipped fingerprint is
//! `WrongFingerprint`, a trailing byte is `TrailingBytes`, and any flip that still decodes
//! decodes to the message that encodes to exactly those bytes (nothing is read loosely).
//! No case panics.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use std::fmt::Debug;

use lcm_types::exo::{
    DepthImageT, FootholdAnalysisT, GaitStateT, JointCommandT, JointStatusT, JointTrajectoryT, ObstacleT,
    PlannerStatusT, PointCloudT, SimStatusT, SwingPlanT,
};
use lcm_types::{DecodeError, Message};

/// `decode_into` gives what `decode` gives, the same message (compared by its encoding,
/// so that a NaN equals itself) or the same error, into a message holding `held` (its
/// buffers full) and into an empty one.
fn decodes_alike<M: Message + PartialEq + Debug + Default + Clone>(bytes: &[u8], held: &M) {
    let encoded = |m: M| m.encode().unwrap();
    let want = M::decode(bytes).map(encoded);
    for mut into in [held.clone(), M::default()] {
        let got = into.decode_into(bytes).map(|()| encoded(into));
        assert_eq!(got, want, "{}: decode_into of {} bytes", M::NAME, bytes.len());
    }
}

fn exercise<M: Message + PartialEq + Debug + Default + Clone>(m: &M) -> usize {
    let good = m.encode().unwrap();
    assert_eq!(&M::decode(&good).unwrap(), m, "{}: round trip", M::NAME);
    let mut into = vec![0xa5; 3];
    m.encode_into(&mut into).unwrap();
    assert_eq!(into, good, "{}: encode_into", M::NAME);
    for len in 0..good.len() {
        decodes_alike(&good[..len], m);
        match M::decode(&good[..len]) {
            Err(DecodeError::Truncated { .. }) => {}
            other => panic!("{}: {len} of {} bytes gave {other:?}", M::NAME, good.len()),
        }
    }
    let mut trailing = good.clone();
    trailing.push(0);
    decodes_alike(&trailing, m);
    assert!(
        matches!(M::decode(&trailing), Err(DecodeError::TrailingBytes { extra: 1 })),
        "{}: a trailing byte",
        M::NAME
    );
    let mut decoded_flips = 0;
    for bit in 0..good.len() * 8 {
        let mut bad = good.clone();
        bad[bit / 8] ^= 1 << (bit % 8);
        decodes_alike(&bad, m);
        match M::decode(&bad) {
            Ok(other) => {
                assert!(bit >= 64, "{}: a flipped fingerprint bit {bit} decoded", M::NAME);
                assert_eq!(
                    other.encode().unwrap(),
                    bad,
                    "{}: bit {bit} decoded loosely to {other:?}",
                    M::NAME
                );
                decoded_flips += 1;
            }
            Err(DecodeError::WrongFingerprint { .. }) => assert!(bit < 64, "{}: bit {bit}", M::NAME),
            Err(e) => assert!(bit >= 64, "{}: bit {bit} in the fingerprint gave {e}", M::NAME),
        }
    }
    decoded_flips
}

fn obstacle(k: f64) -> ObstacleT {
    ObstacleT {
        distance_m: 0.15 * k,
        length_m: 0.17,
        width_m: 0.1,
        height_m: 0.12,
        on_left: k > 1.0,
        on_right: true,
    }
}

#[test]
fn every_exo_decoder_survives_its_own_encoding_damaged() {
    let names = || vec!["left_hip".to_string(), "right_knee".to_string()];
    let flips = [
        exercise(&DepthImageT {
            utime: 7,
            frame_id: "cam".into(),
            width: 2,
            height: 2,
            fx: 400.0,
            fy: 401.0,
            cx: 1.0,
            cy: 0.5,
            depth_scale_m: 0.001,
            n: 4,
            depth: vec![0, 1200, -1, 300],
        }),
        exercise(&FootholdAnalysisT {
            utime: 3,
            plane: [0.0, -0.8, -0.6, 1.0],
            tilt_rad: 0.6,
            camera_height_m: 1.0,
            max_height_m: [0.0, 0.17],
            min_dist_m: [0.0, 0.145],
            foothold_y_m: [0.375, 0.595],
            score: [0.9, 0.7],
            verdict: [FootholdAnalysisT::FREE, FootholdAnalysisT::OBSTACLE],
            num_obstacles: 2,
            obstacles: vec![obstacle(1.0), obstacle(2.0)],
            stage_time_s: [1e-3, 2e-3, 3e-4, 4e-4, 5e-4, 6e-3],
        }),
        exercise(&GaitStateT {
            utime: 9,
            swing_side: GaitStateT::RIGHT,
            support_heel_y_m: 0.235,
            double_support: true,
            imu_pitch_rad: 1.0,
            imu_roll_rad: -0.01,
            goal_y_m: 0.625,
        }),
        exercise(&JointCommandT {
            utime: 1,
            q: [0.1, 0.2, 0.3, 0.4],
            qd: [0.0, -0.1, 0.2, 0.0],
            tau_ff_nm: [1.0, 0.0, 0.0, -1.0],
            kp: [100.0; 4],
            kd: [5.0; 4],
        }),
        exercise(&JointStatusT {
            utime: 11,
            num_joints: 2,
            joint_names: names(),
            q: vec![0.1, 0.2],
            qd: vec![0.0, 0.5],
            tau_nm: vec![3.0, -2.0],
            tracking_error_rad: vec![1e-3, -2e-3],
            fault_flags: JointStatusT::FAULT_WATCHDOG,
            trajectories_received: 4,
            commands_rejected: 1,
            messages_malformed: 2,
        }),
        exercise(&JointTrajectoryT {
            utime: 5,
            num_joints: 2,
            joint_names: names(),
            n: 3,
            t_s: vec![0.0, 0.01, 0.02],
            q: vec![vec![0.1, 0.2], vec![0.11, 0.21], vec![0.12, 0.22]],
            qd: vec![vec![1.0, 1.0], vec![1.0, 1.0], vec![1.0, 1.0]],
        }),
        exercise(&obstacle(1.0)),
        exercise(&PlannerStatusT {
            utime: 2,
            state: PlannerStatusT::RUNNING,
            using_default_gait: true,
            frames_received: 10,
            frames_planned: 8,
            frames_dropped: 1,
            frames_stale: 1,
            steps_planned: 2,
            messages_malformed: 0,
            messages_incomplete: 3,
            steps_landed: 4,
            last_error: "none".into(),
        }),
        exercise(&SimStatusT {
            utime: 5,
            outcome: SimStatusT::FINISHED,
            steps: 7,
            pelvis_y_m: 2.4,
            pelvis_z_m: 0.75,
            heel_y_m: [2.2, 2.55],
            heel_z_m: [0.0, 0.001],
            support_side: 0,
            collision_ticks: 0,
            min_leg_clearance_m: 0.08,
            frames_published: 360,
            messages_malformed: 2,
            reason: String::new(),
        }),
        exercise(&PointCloudT {
            utime: 4,
            frame_id: "camera".into(),
            n: 2,
            points: vec![[1.0, 2.0, 3.0], [-1.0, 0.5, 2.5]],
        }),
        exercise(&SwingPlanT {
            utime: 6,
            backend: "qp".into(),
            status: SwingPlanT::FEASIBLE,
            reason: String::new(),
            num_params: 1,
            param_names: vec!["height_m".into()],
            param_values: vec![0.3],
            clearance_m: 0.01,
            iterations: 12,
            solve_time_s: 1e-3,
            n: 2,
            t_s: vec![0.0, 1.0],
            y_m: vec![-0.1, 0.6],
            z_m: vec![0.0, 0.0],
            vy_mps: vec![0.0, 0.0],
            vz_mps: vec![0.0, 0.0],
        }),
    ];
    // Flips in numbers still decode (to the message those bytes are); each type has some.
    println!("flips that decode, per type: {flips:?}");
    assert!(flips.iter().all(|&f| f > 0));
}
