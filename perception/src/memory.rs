//! Terrain memory: a local 2.5-D map fused from every frame, so that obstacles that left
//! the camera's view still shape the step.
//!
//! The map is a grid of `cell_m` cells over the floor in the world frame (x right, y
//! forward, as the robot frame at the walk's start), held in a fixed ring of cells around
//! the walker: `half_width_m` to each side, `behind_m` behind the pelvis and `ahead_m`
//! ahead of it. Memory is bounded by that window, whatever the walk's length; a cell that
//! leaves it is forgotten. Each frame is placed by odometry (the pelvis's world y) and
//! every cell it observes is overwritten: obstacle points make it an obstacle of their
//! height (the highest point in the cell, at most its cluster's robust height), floor
//! points make it floor — which clears an old obstacle there — and points below the floor
//! a drop. A cell the frame does not observe (out of view, occluded) keeps what it held
//! for `max_age_s`.
//!
//! [`TerrainMap::analysis`] gives the step's view: the current frame's own obstacles,
//! floor and drops, plus every remembered cell the frame did not observe, and the tracks
//! evaluated over both — so with everything in view nothing changes.

use nalgebra::Vector3;
use planner_api::ExoParams;
use serde::{Deserialize, Serialize};

use crate::tracks::{self, TrackGeometry};
use crate::{FootholdAnalysis, Obstacle, PerceptionError, PerceptionSettings};
use planner_api::{Checked, SettingError, Validate};

/// Settings of the terrain memory (`[memory]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MemorySettings {
    /// Fuse frames into the map and plan from it; `false` plans from the current frame
    /// alone.
    pub enabled: bool,
    /// Cell size (m): the voxel leaf.
    pub cell_m: f64,
    /// A cell not observed for this long is forgotten (s).
    pub max_age_s: f64,
    /// The map's extent to each side of the walker (m).
    pub half_width_m: f64,
    /// Its extent behind the pelvis (m).
    pub behind_m: f64,
    /// Its extent ahead of the pelvis (m): beyond the region's horizon (3 m by default)
    /// nothing is planned, and a cropped frame holds nothing beyond the horizon plus
    /// perception's `crop_margin_m`.
    pub ahead_m: f64,
    /// `walk` renders the walker's legs (thigh, shank and foot of each, capsules of the
    /// radii below in their measured pose) and removes them from every frame by the
    /// self-filter ([`crate::self_filter`]).
    pub legs: bool,
    /// The thigh's radius (m).
    pub thigh_radius_m: f64,
    /// The shank's radius (m).
    pub shank_radius_m: f64,
    /// The foot's radius (m).
    pub foot_radius_m: f64,
    /// Points this close to a leg's solid are the leg's (m).
    pub self_filter_margin_m: f64,
    /// How far a remembered cell may have moved against the feet by the next step: the
    /// odometry's drift between the frame that saw it and the frame the next swing is
    /// planned from (m). A `lookahead` foothold keeps this much more from every obstacle
    /// than the swing's enlargement asks, so that the next swing can start from it when
    /// the map, drifted, puts the obstacle nearer. 0 plans to the enlargement alone.
    pub drift_margin_m: f64,
}

impl Default for MemorySettings {
    fn default() -> Self {
        Self {
            enabled: true,
            cell_m: 0.025,
            max_age_s: 30.0,
            half_width_m: 0.5,
            behind_m: 1.0,
            ahead_m: 3.25,
            legs: true,
            thigh_radius_m: 0.07,
            shank_radius_m: 0.05,
            foot_radius_m: 0.035,
            self_filter_margin_m: 0.03,
            drift_margin_m: 0.02,
        }
    }
}

impl Validate for MemorySettings {
    const SECTION: &'static str = "memory";

    /// Checks every setting; errors name the key.
    fn validate(&self) -> Result<(), SettingError> {
        for (key, v) in [
            ("cell_m", self.cell_m),
            ("max_age_s", self.max_age_s),
            ("half_width_m", self.half_width_m),
            ("behind_m", self.behind_m),
            ("ahead_m", self.ahead_m),
            ("thigh_radius_m", self.thigh_radius_m),
            ("shank_radius_m", self.shank_radius_m),
            ("foot_radius_m", self.foot_radius_m),
            ("self_filter_margin_m", self.self_filter_margin_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Self::invalid(key, v, "a finite value > 0"));
            }
        }
        if !(self.drift_margin_m.is_finite() && (0.0..=MAX_DRIFT_MARGIN_M).contains(&self.drift_margin_m)) {
            return Err(Self::invalid(
                "drift_margin_m",
                self.drift_margin_m,
                format!("a finite value in [0, {MAX_DRIFT_MARGIN_M}] m"),
            ));
        }
        let cells = (2.0 * self.half_width_m / self.cell_m) * ((self.behind_m + self.ahead_m) / self.cell_m);
        if cells > MAX_CELLS as f64 {
            return Err(Self::invalid(
                "cell_m",
                self.cell_m,
                format!("a cell large enough for at most {MAX_CELLS} in the window ({cells:.0} now)"),
            ));
        }
        Ok(())
    }
}

/// `v.floor() as i32` (saturating, 0 for NaN) without a libm call
/// ([`planner_api::floor_i64`]): fusion floors every point twice.
fn floor_i32(v: f64) -> i32 {
    planner_api::floor_i64(v).clamp(i32::MIN.into(), i32::MAX.into()) as i32
}

/// Largest [`MemorySettings::drift_margin_m`] (m): a foot's length.
const MAX_DRIFT_MARGIN_M: f64 = 0.25;

/// Most cells a map may hold.
const MAX_CELLS: usize = 1 << 22;

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Terrain {
    /// Seen as floor.
    Floor,
    /// An obstacle of this height (m).
    Obstacle(f32),
    /// Floor missing: points this far below it (m, negative).
    Drop(f32),
}

/// One cell of the ring.
#[derive(Debug, Clone, Copy)]
struct Cell {
    /// The world cell it holds, `(i, j)`; `None` when empty.
    at: Option<(i32, i32)>,
    terrain: Terrain,
    /// An obstacle's points' extent in the cell, world `[x0, x1, y0, y1]` (m): the
    /// obstacle is remembered where it was seen, not over the whole cell.
    span: [f32; 4],
    /// Frames that saw an obstacle here minus frames that saw floor, within
    /// `±MAX_EVIDENCE`: the cell is an obstacle while it is positive, so one frame's stray
    /// points neither make nor clear an obstacle against the frames before.
    evidence: i8,
    seen_s: f64,
}

/// Bound of a cell's evidence.
const MAX_EVIDENCE: i8 = 3;

const EMPTY: Cell = Cell {
    at: None,
    terrain: Terrain::Floor,
    span: [0.0; 4],
    evidence: 0,
    seen_s: f64::NEG_INFINITY,
};

/// A cell's observation in one frame.
#[derive(Debug, Clone, Copy)]
struct Seen {
    floor: bool,
    top: Option<f32>,
    bottom: Option<f32>,
    span: [f32; 4],
}

impl Default for Seen {
    fn default() -> Self {
        Self {
            floor: false,
            top: None,
            bottom: None,
            span: [f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY],
        }
    }
}

/// The local terrain map.
#[derive(Debug, Clone)]
pub struct TerrainMap {
    settings: MemorySettings,
    nx: usize,
    ny: usize,
    ring: Vec<Cell>,
    /// Scratch of one frame's observations, in the ring's layout.
    seen: Vec<Seen>,
    touched: Vec<usize>,
    /// The pelvis's world y, the heading's sine and cosine (about z from the world's y)
    /// and the time of the last fused frame.
    pelvis_y_m: f64,
    heading: (f64, f64),
    last_s: f64,
}

/// Where a frame was taken: the pelvis's world position, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry {
    /// The pelvis's world y (m): the robot frame's origin.
    pub pelvis_y_m: f64,
    /// The robot frame's heading in the world (rad, counter-clockwise seen from above).
    pub yaw_rad: f64,
    /// Time of the frame (s).
    pub t_s: f64,
}

impl TerrainMap {
    /// An empty map.
    pub fn new(settings: &Checked<MemorySettings>) -> Self {
        let nx = (2.0 * settings.half_width_m / settings.cell_m).ceil() as usize + 1;
        let ny = ((settings.behind_m + settings.ahead_m) / settings.cell_m).ceil() as usize + 1;
        Self {
            settings: (**settings).clone(),
            nx,
            ny,
            ring: vec![EMPTY; nx * ny],
            seen: vec![Seen::default(); nx * ny],
            touched: Vec::new(),
            pelvis_y_m: 0.0,
            heading: (0.0, 1.0),
            last_s: f64::NEG_INFINITY,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &MemorySettings {
        &self.settings
    }

    /// Cells the map can hold (its memory bound).
    pub fn capacity(&self) -> usize {
        self.ring.len()
    }

    fn cell_of(&self, x: f64, y: f64) -> (i32, i32) {
        let c = self.settings.cell_m;
        (floor_i32(x / c), floor_i32(y / c))
    }

    /// The ring slot of a world cell inside the window around the pelvis.
    fn slot(&self, (i, j): (i32, i32)) -> Option<usize> {
        let s = &self.settings;
        let c = s.cell_m;
        let (x, y) = ((f64::from(i) + 0.5) * c, (f64::from(j) + 0.5) * c);
        let inside = x.abs() <= s.half_width_m
            && y >= self.pelvis_y_m - s.behind_m
            && y <= self.pelvis_y_m + s.ahead_m;
        inside.then(|| {
            let u = i.rem_euclid(self.nx as i32) as usize;
            let v = j.rem_euclid(self.ny as i32) as usize;
            v * self.nx + u
        })
    }

    /// The scratch slot of the world point `(x, y)` this frame, `None` outside the window.
    /// `last` is the previous point's cell and slot: points in a row mostly share a cell,
    /// which is then looked up once.
    fn observe(&mut self, x: f64, y: f64, last: &mut Option<((i32, i32), Option<usize>)>) -> Option<usize> {
        let cell = self.cell_of(x, y);
        if let Some((c, k)) = *last
            && c == cell
        {
            return k;
        }
        let k = self.slot(cell);
        *last = Some((cell, k));
        let k = k?;
        let s = &self.seen[k];
        if !s.floor && s.top.is_none() && s.bottom.is_none() {
            self.touched.push(k);
        }
        let c = &mut self.ring[k];
        if c.at != Some(cell) {
            *c = Cell {
                at: Some(cell),
                ..EMPTY
            };
        }
        Some(k)
    }

    /// A robot-frame floor position `(x, y)` in the world, by the last odometry.
    fn to_world(&self, x: f64, y: f64) -> (f64, f64) {
        let (sin, cos) = self.heading;
        (cos * x - sin * y, sin * x + cos * y + self.pelvis_y_m)
    }

    /// A world floor position in the robot frame, by the last odometry.
    fn to_robot(&self, x: f64, y: f64) -> (f64, f64) {
        let (sin, cos) = self.heading;
        let dy = y - self.pelvis_y_m;
        (cos * x + sin * dy, -sin * x + cos * dy)
    }

    /// Fuses one frame's analysis, taken at `at`.
    pub fn fuse(&mut self, analysis: &FootholdAnalysis, at: Odometry) {
        self.pelvis_y_m = at.pelvis_y_m;
        self.heading = at.yaw_rad.sin_cos();
        self.last_s = at.t_s;
        let mut last = None;
        for p in &analysis.floor_robot {
            // Where its ray meets the floor: the pixels past a drop's edge, taken for
            // floor, mark no cell beyond it (as [`TrackGeometry::along_ray_to_floor`]
            // takes a frame's).
            let p = analysis.frame.along_ray_to_floor(p);
            let (x, y) = self.to_world(p.x, p.y);
            if let Some(k) = self.observe(x, y, &mut last) {
                self.seen[k].floor = true;
            }
        }
        for p in &analysis.drops_robot {
            let (x, y) = self.to_world(p.x, p.y);
            if let Some(k) = self.observe(x, y, &mut last) {
                let z = p.z as f32;
                let s = &mut self.seen[k];
                s.bottom = Some(s.bottom.map_or(z, |b| b.min(z)));
            }
        }
        for o in &analysis.obstacles {
            let cap = o.height_m as f32;
            for p in &o.points_robot {
                let (x, y) = self.to_world(p.x, p.y);
                if let Some(k) = self.observe(x, y, &mut last) {
                    let (x, y, z) = (x as f32, y as f32, (p.z as f32).min(cap));
                    let s = &mut self.seen[k];
                    s.top = Some(s.top.map_or(z, |t| t.max(z)));
                    s.span = [
                        s.span[0].min(x),
                        s.span[1].max(x),
                        s.span[2].min(y),
                        s.span[3].max(y),
                    ];
                }
            }
        }
        for i in 0..self.touched.len() {
            let k = self.touched[i];
            let s = std::mem::take(&mut self.seen[k]);
            let c = &mut self.ring[k];
            match (s.top, s.bottom) {
                (Some(h), _) => {
                    c.evidence = (c.evidence + 1).min(MAX_EVIDENCE);
                    if c.evidence > 0 {
                        c.span = s.span;
                        c.terrain = Terrain::Obstacle(h);
                    }
                }
                (None, drop) => {
                    c.evidence = (c.evidence - 1).max(-MAX_EVIDENCE);
                    if c.evidence <= 0 {
                        c.terrain = drop.map_or(Terrain::Floor, Terrain::Drop);
                    }
                }
            }
            c.seen_s = at.t_s;
        }
        self.touched.clear();
    }

    /// The remembered cells in the window around the pelvis, not observed by the last
    /// fused frame and younger than `max_age_s`: `(world x, world y, terrain)` of each
    /// cell's centre.
    pub fn remembered(&self) -> Vec<(f64, f64, Terrain)> {
        self.remembered_cells()
            .map(|(x, y, terrain, _)| (x, y, terrain))
            .collect()
    }

    /// As [`Self::remembered`], with each cell's obstacle span.
    fn remembered_cells(&self) -> impl Iterator<Item = (f64, f64, Terrain, [f32; 4])> + '_ {
        let c = self.settings.cell_m;
        self.ring.iter().filter_map(move |cell| {
            let at = cell.at?;
            let fresh = cell.seen_s < self.last_s && self.last_s - cell.seen_s <= self.settings.max_age_s;
            (fresh && self.slot(at).is_some()).then(|| {
                (
                    (f64::from(at.0) + 0.5) * c,
                    (f64::from(at.1) + 0.5) * c,
                    cell.terrain,
                    cell.span,
                )
            })
        })
    }

    /// Every cell in the window younger than `max_age_s`, the last frame's included:
    /// `(world x, world y, terrain, age s)`, for pictures.
    pub fn cells(&self) -> Vec<(f64, f64, Terrain, f64)> {
        let c = self.settings.cell_m;
        self.ring
            .iter()
            .filter_map(|cell| {
                let at = cell.at?;
                let age = self.last_s - cell.seen_s;
                (age <= self.settings.max_age_s && self.slot(at).is_some()).then(|| {
                    (
                        (f64::from(at.0) + 0.5) * c,
                        (f64::from(at.1) + 0.5) * c,
                        cell.terrain,
                        age,
                    )
                })
            })
            .collect()
    }

    /// The step's view from the last fused frame, `current` (its analysis): its own
    /// obstacles, floor and drops, the remembered cells it did not observe (as obstacles
    /// clustered cell by cell, floor and drop points in the robot frame), and the tracks
    /// over both.
    pub fn analysis(
        &self,
        current: &FootholdAnalysis,
        params: &Checked<ExoParams>,
        settings: &Checked<PerceptionSettings>,
    ) -> Result<FootholdAnalysis, PerceptionError> {
        self.analysis_hidden(current, &[], params, settings)
    }

    /// As [`Self::analysis`], the floor at `hidden` (robot frame `(x, y)`: what the
    /// walker's own legs hide from the frame, [`crate::self_filter::Removed::shadow`]) out
    /// of view too: remembered cells there count.
    pub fn analysis_hidden(
        &self,
        current: &FootholdAnalysis,
        hidden: &[[f64; 2]],
        params: &Checked<ExoParams>,
        settings: &Checked<PerceptionSettings>,
    ) -> Result<FootholdAnalysis, PerceptionError> {
        let c = self.settings.cell_m;
        // The floor points beside the remembered cells' are the current frame's.
        let geometry = TrackGeometry::new(params).seen_from(current.frame.camera_height_m);
        let mut out = current.clone();
        let mut cells: Vec<[i64; 3]> = Vec::new();
        let mut seen: Vec<(f64, [f32; 4])> = Vec::new();
        // The current frame decides what it can see: memory fills in only what lies nearer
        // than the nearest floor it sees (below the view, and under and behind the
        // walker). Cells in view but unseen (behind an obstacle) stay unknown, as in a
        // single frame; the map keeps them for when they pass below the view.
        let view_starts_y = current
            .floor_robot
            .iter()
            .map(|p| p.y)
            .fold(f64::INFINITY, f64::min);
        let hidden: std::collections::HashSet<(i32, i32)> = hidden
            .iter()
            .map(|p| {
                let (x, y) = self.to_world(p[0], p[1]);
                self.cell_of(x, y)
            })
            .collect();
        for (x, y, terrain, span) in self.remembered_cells() {
            let (rx, ry) = self.to_robot(x, y);
            if ry >= view_starts_y && !hidden.contains(&self.cell_of(x, y)) {
                continue;
            }
            match terrain {
                Terrain::Floor => out.floor_robot.push(Vector3::new(rx, ry, 0.0)),
                Terrain::Drop(d) => out.drops_robot.push(Vector3::new(rx, ry, f64::from(d))),
                Terrain::Obstacle(h) => {
                    cells.push([(x / c).floor() as i64, (y / c).floor() as i64, 0]);
                    seen.push((f64::from(h), span));
                }
            }
        }
        let labels = crate::cell_index::clusters(&cells, i64::from(settings.cluster_reach_cells));
        let groups = labels.iter().max().map_or(0, |m| m + 1);
        let mut points: Vec<Vec<Vector3<f64>>> = vec![Vec::new(); groups];
        for (&(h, [x0, x1, y0, y1]), &l) in seen.iter().zip(&labels) {
            // The corners and edge middles of where the obstacle was seen in the cell.
            let (x0, x1, y0, y1) = (f64::from(x0), f64::from(x1), f64::from(y0), f64::from(y1));
            for y in [y0, (y0 + y1) / 2.0, y1] {
                for x in [x0, x1] {
                    let (rx, ry) = self.to_robot(x, y);
                    points[l].push(Vector3::new(rx, ry, h));
                }
            }
        }
        let remembered: Vec<Obstacle> = points
            .into_iter()
            .map(|pts| crate::obstacles::measure(pts, &geometry))
            .collect();
        out.obstacles.extend(remembered);
        out.tracks = tracks::evaluate(
            params,
            &geometry,
            &settings.score(),
            &out.obstacles,
            &out.floor_robot,
            &out.drops_robot,
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
