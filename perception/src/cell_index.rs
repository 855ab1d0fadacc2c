//! Neighbours among a set of voxel cells in time linear in the cells: the cells sorted by
//! `(z, y, x)` form runs of equal `(z, y)` (rows along x); a dense table over the rows'
//! bounding rectangle finds a row in O(1) (binary search over the rows when that table
//! would be too large), and a binary search in the row finds the first x in reach. The
//! later half of a neighbourhood of reach r (the cells after its centre in that order,
//! which is all a pass over every cell needs) costs 2r² + 2r + 1 row lookups, against
//! (2r + 1)² for the whole, and a scan of the cells actually there — no hash probe per
//! neighbouring cell.

/// Largest dense row table (entries); beyond it rows are found by binary search.
const MAX_TABLE: usize = 1 << 22;

/// The cells of a set, indexed for neighbour queries.
#[derive(Debug, Clone, Default)]
pub struct CellIndex {
    /// The cells, sorted by `(z, y, x)`.
    cells: Vec<[i64; 3]>,
    /// For each sorted position, the caller's index of the cell.
    order: Vec<usize>,
    /// Rows: `(z, y, start, end)` into `cells`.
    rows: Vec<(i64, i64, usize, usize)>,
    /// Dense row table over `[z0, z0 + nz) × [y0, y0 + ny)`: row index + 1, 0 for none.
    table: Vec<u32>,
    z0: i64,
    y0: i64,
    ny: i64,
    nz: i64,
}

impl CellIndex {
    /// Indexes `cells` (distinct; any order).
    #[cfg(test)]
    pub fn new(cells: &[[i64; 3]]) -> Self {
        let mut index = Self::default();
        index.rebuild(cells);
        index
    }

    /// Indexes `cells` (distinct; any order) into this index's buffers.
    pub fn rebuild(&mut self, cells: &[[i64; 3]]) {
        let key = |c: &[i64; 3]| (c[2], c[1], c[0]);
        self.order.clear();
        self.order.extend(0..cells.len());
        if !cells.is_sorted_by_key(key) {
            self.order.sort_unstable_by_key(|&i| key(&cells[i]));
        }
        self.cells.clear();
        self.cells.extend(self.order.iter().map(|&i| cells[i]));
        self.rows.clear();
        for (k, c) in self.cells.iter().enumerate() {
            match self.rows.last_mut() {
                Some(r) if r.0 == c[2] && r.1 == c[1] => r.3 = k + 1,
                _ => self.rows.push((c[2], c[1], k, k + 1)),
            }
        }
        let (mut z0, mut z1, mut y0, mut y1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        for r in &self.rows {
            (z0, z1, y0, y1) = (z0.min(r.0), z1.max(r.0), y0.min(r.1), y1.max(r.1));
        }
        let (nz, ny) = if self.rows.is_empty() {
            (0, 0)
        } else {
            (z1 - z0 + 1, y1 - y0 + 1)
        };
        let dense = nz
            .checked_mul(ny)
            .and_then(|n| usize::try_from(n).ok())
            .filter(|&n| n <= MAX_TABLE && self.rows.len() < u32::MAX as usize);
        self.table.clear();
        if let Some(n) = dense {
            self.table.resize(n, 0);
            for (i, r) in self.rows.iter().enumerate() {
                self.table[((r.0 - z0) * ny + (r.1 - y0)) as usize] = i as u32 + 1;
            }
        }
        (self.z0, self.y0, self.ny, self.nz) = (z0, y0, ny, nz);
    }

    /// The row `(z, y)` as a range into the sorted cells.
    fn row(&self, z: i64, y: i64) -> Option<(usize, usize)> {
        if self.table.is_empty() {
            let i = self.rows.binary_search_by_key(&(z, y), |r| (r.0, r.1)).ok()?;
            let r = self.rows[i];
            return Some((r.2, r.3));
        }
        let (dz, dy) = (z - self.z0, y - self.y0);
        if dz < 0 || dz >= self.nz || dy < 0 || dy >= self.ny {
            return None;
        }
        let slot = self.table[(dz * self.ny + dy) as usize];
        let r = self.rows.get(slot.checked_sub(1)? as usize)?;
        Some((r.2, r.3))
    }

    /// Calls `f` with the caller's index of every cell within `reach` cells of `cell` per
    /// axis that comes after `cell` in `(z, y, x)` order: the rows before it are not
    /// looked up, so a pass over every cell meets each pair of neighbours once.
    pub fn for_each_later_within(&self, cell: [i64; 3], reach: i64, mut f: impl FnMut(usize)) {
        let [cx, cy, cz] = cell;
        for z in cz..=cz + reach {
            for y in if z == cz { cy } else { cy - reach }..=cy + reach {
                let Some((start, end)) = self.row(z, y) else {
                    continue;
                };
                let row = &self.cells[start..end];
                let first = if (z, y) == (cz, cy) {
                    row.partition_point(|c| c[0] <= cx)
                } else {
                    row.partition_point(|c| c[0] < cx - reach)
                };
                for (k, c) in row.iter().enumerate().skip(first) {
                    if c[0] > cx + reach {
                        break;
                    }
                    f(self.order[start + k]);
                }
            }
        }
    }
}

/// The clusters of `cells` (distinct) under "within `reach` cells per axis": a label per
/// cell, numbered in the order of each cluster's first cell.
///
/// Cells are grouped into blocks of `reach` cells per axis — two cells of one block are
/// within reach, so a block is connected — and only blocks next to each other are
/// compared, each pair once, cell by cell until one pair is within reach.
pub fn clusters(cells: &[[i64; 3]], reach: i64) -> Vec<usize> {
    let mut labels = Vec::new();
    clusters_in(cells, reach, &mut ClusterScratch::default(), &mut labels);
    labels
}

/// The working buffers of [`clusters_in`], kept from call to call.
#[derive(Debug, Clone, Default)]
pub struct ClusterScratch {
    /// Per cell: its block.
    cell_blocks: Vec<[i64; 3]>,
    /// Per cell: its block's packed key (or its place in the blocks' order) and index.
    keyed: Vec<(u64, u32)>,
    /// The radix sort's other buffer.
    sort: Vec<(u64, u32)>,
    /// Per cell: its block `(z, y, x)`, for blocks that do not pack.
    wide: Vec<((i64, i64, i64), usize)>,
    /// The cells in block order.
    order: Vec<usize>,
    /// The blocks `[x, y, z]` and their members (ranges of `order`).
    blocks: Vec<[i64; 3]>,
    members: Vec<(usize, usize)>,
    parent: Vec<usize>,
    root_label: Vec<usize>,
    index: CellIndex,
}

/// The cells in block order, `(block [x, y, z], cell)`, into `order`, and the blocks with
/// their members (ranges of `order`).
fn group(
    sorted: impl Iterator<Item = ([i64; 3], usize)>,
    order: &mut Vec<usize>,
    blocks: &mut Vec<[i64; 3]>,
    members: &mut Vec<(usize, usize)>,
) {
    for (k, (b, i)) in sorted.enumerate() {
        order.push(i);
        match (blocks.last(), members.last_mut()) {
            (Some(last), Some(m)) if *last == b => m.1 = k + 1,
            _ => {
                blocks.push(b);
                members.push((k, k + 1));
            }
        }
    }
}

/// [`clusters`] into `labels`, with `scratch`'s buffers: nothing is allocated once they
/// have grown to the largest set yet.
pub fn clusters_in(cells: &[[i64; 3]], reach: i64, scratch: &mut ClusterScratch, labels: &mut Vec<usize>) {
    let size = reach.max(1);
    let ClusterScratch {
        cell_blocks,
        keyed,
        sort,
        wide,
        order,
        blocks,
        members,
        parent,
        root_label,
        index,
    } = scratch;
    // Block keys (z, y, x) first for the index's row order; packed into 64 bits and
    // radix-sorted when the blocks span less than 2²¹ per axis (52 km of 2.5 cm cells).
    cell_blocks.clear();
    cell_blocks.extend(cells.iter().map(|c| c.map(|v| v.div_euclid(size))));
    let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
    for b in cell_blocks.iter() {
        for a in 0..3 {
            (lo[a], hi[a]) = (lo[a].min(b[2 - a]), hi[a].max(b[2 - a]));
        }
    }
    const BITS: u32 = 21;
    order.clear();
    blocks.clear();
    members.clear();
    let packs = cells.len() < u32::MAX as usize
        && (0..3).all(|a| hi[a].checked_sub(lo[a]).is_some_and(|span| span < 1 << BITS));
    if packs {
        keyed.clear();
        keyed.extend(cell_blocks.iter().enumerate().map(|(i, b)| {
            let (z, y, x) = (
                (b[2] - lo[0]) as u64,
                (b[1] - lo[1]) as u64,
                (b[0] - lo[2]) as u64,
            );
            ((z << (2 * BITS)) | (y << BITS) | x, i as u32)
        }));
        crate::voxel::radix_sort(keyed, sort, |it| it.0);
        let unpack = |k: u64| {
            let field = |s: u32| ((k >> s) & ((1 << BITS) - 1)) as i64;
            [field(0) + lo[2], field(BITS) + lo[1], field(2 * BITS) + lo[0]]
        };
        group(
            keyed.iter().map(|&(key, i)| (unpack(key), i as usize)),
            order,
            blocks,
            members,
        );
    } else {
        wide.clear();
        wide.extend(
            cell_blocks
                .iter()
                .enumerate()
                .map(|(i, b)| ((b[2], b[1], b[0]), i)),
        );
        wide.sort_unstable();
        group(
            wide.iter().map(|&((z, y, x), i)| ([x, y, z], i)),
            order,
            blocks,
            members,
        );
    }
    parent.clear();
    parent.extend(0..cells.len());
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let union = |parent: &mut [usize], a: usize, b: usize| {
        let (ra, rb) = (find(parent, a), find(parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    };
    for &(start, end) in members.iter() {
        for k in start + 1..end {
            union(parent, order[start], order[k]);
        }
    }
    let within = |a: &[i64; 3], b: &[i64; 3]| (0..3).all(|x| (a[x] - b[x]).abs() <= reach);
    index.rebuild(blocks);
    for (i, block) in blocks.iter().enumerate() {
        let (s0, e0) = members[i];
        // Blocks are in `(z, y, x)` order: the later ones are those of larger index.
        index.for_each_later_within(*block, 1, |j| {
            let (s1, e1) = members[j];
            // Already one cluster (through other blocks): nothing to compare.
            if find(parent, order[s0]) == find(parent, order[s1]) {
                return;
            }
            let touching = order[s0..e0]
                .iter()
                .any(|&a| order[s1..e1].iter().any(|&b| within(&cells[a], &cells[b])));
            if touching {
                union(parent, order[s0], order[s1]);
            }
        });
    }
    labels.clear();
    root_label.clear();
    root_label.resize(cells.len(), usize::MAX);
    let mut next = 0;
    for i in 0..cells.len() {
        let r = find(parent, i);
        if root_label[r] == usize::MAX {
            root_label[r] = next;
            next += 1;
        }
        labels.push(root_label[r]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(cells: &[[i64; 3]], c: [i64; 3], reach: i64) -> Vec<usize> {
        (0..cells.len())
            .filter(|&i| (0..3).all(|a| (cells[i][a] - c[a]).abs() <= reach))
            .collect()
    }

    #[test]
    fn later_neighbours_are_those_of_a_brute_force_scan() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut seen = [false; 2];
        for (span, far) in [(12i64, false), (12, true)] {
            let mut cells: Vec<[i64; 3]> = (0..400)
                .map(|_| {
                    [
                        rng.random_range(-span..span),
                        rng.random_range(-span..span),
                        rng.random_range(-span..span),
                    ]
                })
                .collect();
            if far {
                // Far apart rows: the dense table would be too large, rows are searched.
                cells.push([0, 3_000_000, -3_000_000]);
                cells.push([1, 3_000_000, -3_000_000]);
            }
            cells.sort_unstable();
            cells.dedup();
            let index = CellIndex::new(&cells);
            assert_eq!(index.table.is_empty(), far);
            assert_eq!(index.cells.len(), cells.len());
            for reach in [1, 2] {
                for probe in cells
                    .iter()
                    .take(60)
                    .chain(&[[0, 0, 0], [0, 3_000_000, -3_000_000]])
                {
                    let key = |c: &[i64; 3]| (c[2], c[1], c[0]);
                    let mut got = Vec::new();
                    index.for_each_later_within(*probe, reach, |i| got.push(i));
                    got.sort_unstable();
                    let mut want = brute(&cells, *probe, reach);
                    // Neither the probe nor every neighbour: the order decides.
                    let all = want.len();
                    want.retain(|&i| key(&cells[i]) > key(probe));
                    assert_eq!(got, want, "later than {probe:?}, reach {reach}");
                    seen[usize::from(want.len() < all)] = true;
                }
            }
        }
        assert!(
            seen[0] && seen[1],
            "some probes had earlier neighbours, some none"
        );
        let empty = CellIndex::new(&[]);
        empty.for_each_later_within([0, 0, 0], 2, |_| panic!("no cells"));
    }

    /// Clusters by breadth-first search over a brute-force neighbour scan.
    fn brute_clusters(cells: &[[i64; 3]], reach: i64) -> Vec<usize> {
        let mut label = vec![usize::MAX; cells.len()];
        let mut next = 0;
        for start in 0..cells.len() {
            if label[start] != usize::MAX {
                continue;
            }
            label[start] = next;
            let mut stack = vec![start];
            while let Some(i) = stack.pop() {
                for j in brute(cells, cells[i], reach) {
                    if label[j] == usize::MAX {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
            next += 1;
        }
        label
    }

    #[test]
    fn clusters_are_those_of_a_breadth_first_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (n, span) in [(300usize, 16i64), (800, 25), (150, 12), (8192, 55)] {
            let mut cells: Vec<[i64; 3]> = (0..n)
                .map(|_| [0, 1, 2].map(|_| rng.random_range(-span..span)))
                .collect();
            if n == 150 {
                // Blocks farther apart than the packed sort key holds: the tuple sort.
                cells.push([0, 5_000_000, 0]);
                cells.push([1, 5_000_001, 0]);
            }
            cells.sort_unstable();
            cells.dedup();
            for reach in [1, 2, 3] {
                let got = clusters(&cells, reach);
                let want = brute_clusters(&cells, reach);
                assert_eq!(got, want, "n {n} span {span} reach {reach}");
                // Neither one cluster nor one per cell: the test has something to decide.
                let count = want.iter().max().map_or(0, |m| m + 1);
                assert!(
                    count > 1 && count < cells.len(),
                    "{count} clusters of {}",
                    cells.len()
                );
            }
        }
    }
}
