//! Decoding garbage never panics and fails with a typed error; valid messages round-trip.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use lcm_types::exo::{
    DepthImageT, FootholdAnalysisT, GaitStateT, JointCommandT, JointStatusT, JointTrajectoryT, ObstacleT,
    PlannerStatusT, PointCloudT, SimStatusT, SwingPlanT,
};
use lcm_types::rtest::{HeaderT, JointNamesT};
use lcm_types::{DecodeError, EncodeError, Message};
use proptest::prelude::*;

fn cloud(points: Vec<[f32; 3]>) -> PointCloudT {
    PointCloudT {
        utime: 1,
        frame_id: "camera".into(),
        n: points.len() as i32,
        points,
    }
}

#[test]
fn each_malformation_has_its_error() {
    let good = cloud(vec![[1.0, 2.0, 3.0]]).encode().unwrap();
    let mut wrong_fp = good.clone();
    wrong_fp[0] ^= 1;
    assert!(matches!(
        PointCloudT::decode(&wrong_fp),
        Err(DecodeError::WrongFingerprint { .. })
    ));
    assert!(matches!(
        PointCloudT::decode(&good[..good.len() - 1]),
        Err(DecodeError::Truncated { .. })
    ));
    let mut trailing = good.clone();
    trailing.push(0);
    assert!(matches!(
        PointCloudT::decode(&trailing),
        Err(DecodeError::TrailingBytes { extra: 1 })
    ));
    // frame_id: length 7 ("camera" + NUL) at offset 16; break the NUL, then the UTF-8.
    let mut unterminated = good.clone();
    unterminated[16 + 4 + 6] = b'x';
    assert!(matches!(
        PointCloudT::decode(&unterminated),
        Err(DecodeError::BadString {
            reason: "unterminated string",
            ..
        })
    ));
    // Found by the decode_point_cloud_t fuzz target: a NUL inside the string decoded to a
    // String that could not be encoded again (and that C peers would read cut short).
    let mut inner_nul = good.clone();
    inner_nul[16 + 4 + 2] = 0;
    assert!(matches!(
        PointCloudT::decode(&inner_nul),
        Err(DecodeError::BadString {
            reason: "NUL inside the string",
            ..
        })
    ));
    let mut not_utf8 = good.clone();
    not_utf8[16 + 4] = 0xff;
    assert!(matches!(
        PointCloudT::decode(&not_utf8),
        Err(DecodeError::BadString {
            reason: "not UTF-8",
            ..
        })
    ));
    // n = −1.
    let mut negative = good.clone();
    let at = 16 + 4 + 7;
    negative[at..at + 4].copy_from_slice(&(-1i32).to_be_bytes());
    assert!(matches!(
        PointCloudT::decode(&negative),
        Err(DecodeError::NegativeLength { value: -1, .. })
    ));
    // n = 2^31 − 1 with 12 bytes left: refused before allocating.
    let mut huge = good;
    huge[at..at + 4].copy_from_slice(&i32::MAX.to_be_bytes());
    assert!(matches!(
        PointCloudT::decode(&huge),
        Err(DecodeError::Truncated { .. })
    ));
    // A bool byte of 2.
    let status = PlannerStatusT {
        last_error: String::new(),
        ..Default::default()
    }
    .encode()
    .unwrap();
    let mut bad_bool = status;
    bad_bool[8 + 8 + 1] = 2;
    assert!(matches!(
        PlannerStatusT::decode(&bad_bool),
        Err(DecodeError::BadBool { value: 2, .. })
    ));
}

#[test]
fn encoding_checks_lengths_and_nul() {
    let mut c = cloud(vec![[1.0, 2.0, 3.0]]);
    c.n = 2;
    assert!(matches!(c.encode(), Err(EncodeError::LengthMismatch { .. })));
    let c = PointCloudT {
        frame_id: "a\0b".into(),
        ..cloud(vec![])
    };
    assert!(matches!(c.encode(), Err(EncodeError::NulInString { .. })));
    let f = FootholdAnalysisT {
        max_height_m: [f64::NAN; 2],
        min_dist_m: [0.1; 2],
        foothold_y_m: [0.3; 2],
        score: [1.0; 2],
        verdict: [FootholdAnalysisT::FREE, FootholdAnalysisT::BLOCKED],
        num_obstacles: 1,
        obstacles: vec![ObstacleT {
            distance_m: 0.15,
            on_right: true,
            ..Default::default()
        }],
        ..Default::default()
    };
    let back = FootholdAnalysisT::decode(&f.encode().unwrap()).unwrap();
    assert_eq!(back.obstacles, f.obstacles);
    assert!(back.max_height_m[0].is_nan());
}

proptest! {
    #[test]
    fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        // Every decoder behind every fingerprint: each reaches its body with its own.
        macro_rules! all {
            ($($t:ty),*) => {
                for prefix in [$(<$t>::FINGERPRINT),*] {
                    let mut b = prefix.to_be_bytes().to_vec();
                    b.extend_from_slice(&bytes);
                    $(let _ = <$t>::decode(&b);)*
                }
            };
        }
        all!(DepthImageT, FootholdAnalysisT, GaitStateT, JointCommandT, JointStatusT, JointTrajectoryT,
            ObstacleT, PlannerStatusT, PointCloudT, SimStatusT, SwingPlanT, JointNamesT, HeaderT);
    }

    #[test]
    fn clouds_round_trip(points in proptest::collection::vec(any::<[f32; 3]>(), 0..50), utime in any::<i64>()) {
        let c = PointCloudT { utime, ..cloud(points) };
        let back = PointCloudT::decode(&c.encode().unwrap()).unwrap();
        // Compare bit patterns: NaN payloads must survive too.
        let bits = |m: &PointCloudT| m.points.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back), bits(&c));
        prop_assert_eq!(back.utime, utime);
    }

    #[test]
    fn joint_trajectories_round_trip(n in 0usize..30, names in proptest::collection::vec("[a-z_]{1,12}", 0..8)) {
        let m = names.len();
        let t = JointTrajectoryT {
            utime: 5,
            num_joints: m as i32,
            joint_names: names,
            n: n as i32,
            t_s: (0..n).map(|i| i as f64 * 0.01).collect(),
            q: (0..n).map(|i| vec![i as f64; m]).collect(),
            qd: (0..n).map(|i| vec![-(i as f64); m]).collect(),
        };
        prop_assert_eq!(JointTrajectoryT::decode(&t.encode().unwrap()).unwrap(), t);
    }

    /// A stream of messages of any sizes decoded into one kept message: each is the
    /// message sent, whatever the one before left in its vectors and strings.
    #[test]
    fn a_kept_message_decodes_each_of_a_stream(
        sizes in proptest::collection::vec((0usize..12, 0usize..5, 0usize..20), 1..8),
    ) {
        let mut kept = JointTrajectoryT::default();
        let mut kept_names = JointNamesT::default();
        for (k, &(n, m, len)) in sizes.iter().enumerate() {
            let t = JointTrajectoryT {
                utime: k as i64,
                num_joints: m as i32,
                joint_names: (0..m).map(|j| "q".repeat(len + j)).collect(),
                n: n as i32,
                t_s: (0..n).map(|i| i as f64).collect(),
                q: (0..n).map(|i| vec![(i * k) as f64; m]).collect(),
                qd: (0..n).map(|i| vec![-((i + k) as f64); m]).collect(),
            };
            kept.decode_into(&t.encode().unwrap()).unwrap();
            prop_assert_eq!(&kept, &t);
            let names = JointNamesT {
                num: m as i8,
                names: (0..m).map(|j| "x".repeat(len * j)).collect(),
                codes: [k as i16, -1],
                nbytes: len as i32,
                blob: (0..len).map(|i| (i + k) as u8).collect(),
                kp: [k as f64; 3],
                gains: [[1.0, n as f64], [len as f64, 4.0]],
                big: -(k as i64),
            };
            kept_names.decode_into(&names.encode().unwrap()).unwrap();
            prop_assert_eq!(&kept_names, &names);
        }
    }
}
