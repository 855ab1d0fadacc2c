//! Seeded rooms: low boxes in the tracks between two tall walls beside them and one across
//! the far end, seen by a D455 with flying pixels at every depth edge (half the pixels
//! within the band) from a pelvis mount —
//! the scenes in which perception must find the boxes and ignore the walls.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{CameraSpec, SceneBox};

/// One room.
#[derive(Debug, Clone)]
pub struct Room {
    /// Every box, the walls included.
    pub boxes: Vec<SceneBox>,
    /// Which of them are walls.
    pub walls: Vec<usize>,
    /// The camera.
    pub camera: CameraSpec,
}

/// The room of `seed`: 1–2 boxes 5–17 cm high in the tracks (|x| in 0.05–0.15 m at the
/// default feet), walls 1–2 m high with their inner faces 0.3–0.8 m either side, ending
/// 1.2–2.4 m ahead, and one across 2.5–4 m ahead; the camera 0.9–1.1 m high, pitched 45–60° (the boxes in view).
pub fn room(seed: u64) -> Room {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut boxes = Vec::new();
    for k in 0..rng.random_range(1..=2usize) {
        let side = if (k as u64 + seed).is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        boxes.push(SceneBox {
            center_x_m: side * rng.random_range(0.09..0.11),
            near_y_m: 0.3 + 0.45 * k as f64 + rng.random_range(0.0..0.15),
            length_m: rng.random_range(0.08..0.2),
            width_m: rng.random_range(0.12..0.2),
            height_m: rng.random_range(0.05..0.17),
            yaw_deg: 0.0,
        });
    }
    let first_wall = boxes.len();
    for side in [-1.0, 1.0] {
        // A wall beside the tracks, ending (a doorway) 1.2–2.4 m ahead: its end stands
        // against the floor behind it.
        let inner = rng.random_range(0.3..0.8);
        boxes.push(SceneBox {
            center_x_m: side * (inner + 0.05),
            near_y_m: -0.5,
            length_m: rng.random_range(1.7..2.9),
            width_m: 0.1,
            height_m: rng.random_range(1.0..2.0),
            yaw_deg: 0.0,
        });
    }
    boxes.push(SceneBox {
        center_x_m: 0.0,
        near_y_m: rng.random_range(2.5..4.0),
        length_m: 0.1,
        width_m: 3.0,
        height_m: 2.0,
        yaw_deg: 0.0,
    });
    let camera = CameraSpec {
        height_m: rng.random_range(0.9..1.1),
        pitch_deg: rng.random_range(45.0..60.0),
        seed,
        flying_pixel_share: None,
        ..CameraSpec::default()
    };
    Room {
        walls: (first_wall..boxes.len()).collect(),
        boxes,
        camera,
    }
}
