//! The official LCM 1.5.3 reference (`../shared/reference/lcm/vectors.json`): our
//! fingerprints equal lcm-gen's, and decoding then re-encoding reproduces its bytes.

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use lcm_types::Message;
use lcm_types::rtest::{HeaderT, JointNamesT, JointTrajT, PointCloudT};

fn vectors() -> serde_json::Value {
    let p = format!(
        "{}/../../shared/reference/lcm/vectors.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn check<M: Message + PartialEq + std::fmt::Debug + Default>(name: &str) -> M {
    let v = vectors();
    let case = &v[name];
    let fp = u64::from_str_radix(case["fingerprint"].as_str().unwrap().trim_start_matches("0x"), 16).unwrap();
    assert_eq!(
        M::FINGERPRINT,
        fp,
        "{name}: fingerprint {:#018x} vs lcm-gen {fp:#018x}",
        M::FINGERPRINT
    );
    let bytes = hex(case["hex"].as_str().unwrap());
    assert_eq!(bytes.len() as u64, case["len"].as_u64().unwrap());
    let msg = M::decode(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(msg.encode().unwrap(), bytes, "{name}: re-encoding differs");
    let mut into = M::default();
    for round in 0..2 {
        into.decode_into(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(into, msg, "{name}: decode_into, round {round}");
    }
    msg
}

#[test]
fn header_t() {
    let m: HeaderT = check("header_t");
    assert_eq!((m.utime, m.seq), (42, 7));
}

#[test]
fn point_cloud_t() {
    let m: PointCloudT = check("point_cloud_t");
    assert_eq!(m.frame_id, "depth");
    assert_eq!(m.points, vec![[1.0, 2.0, 3.0], [-0.5, 0.25, 0.001]]);
    assert!(m.is_dense);
}

#[test]
fn joint_names_t() {
    let m: JointNamesT = check("joint_names_t");
    assert_eq!(m.names, ["hip", "knee", "ankleé"]);
    assert_eq!(JointNamesT::NDOF, 3);
}

#[test]
fn joint_traj_t() {
    let m: JointTrajT = check("joint_traj_t");
    assert_eq!(m.joint_names, ["j1", "j2"]);
    assert_eq!(m.points.len(), 2);
    // Into a message with more of everything: each nested point is cut to its own.
    let mut held = m.clone();
    held.joint_names.push("a longer name than any".into());
    held.points.extend(m.points.iter().cloned());
    for p in &mut held.points {
        p.q.extend([9.0; 5]);
        p.qd.clear();
    }
    held.decode_into(&m.encode().unwrap()).unwrap();
    assert_eq!(held, m);
}
