//! The region-based dynamic inference of non-feature vertices (paper, section 4.2),
//! precomputed once per avatar into a table so that each frame is one tight loop.
//!
//! The paper moves a non-feature vertex `i` by `Vⁱ = Σⱼ ω(d_ij) · Vʲ` over its `N`
//! nearest already-animated vertices, distances sorted ascending, with the
//! inverse-order weights `ω(d_ij) = d_ij' / Σⱼ d_ij`, `j' = N + 1 − j`; inferred
//! vertices join the control set, so the animation grows outward from the feature
//! vertices, and fewer than 10 neighbours suffice. None of that depends on the frame,
//! so [`InferenceTable::build`] does it once: the processing order is the geodesic
//! distance from the moving control vertices, and for each vertex the neighbours and
//! weights are fixed. [`InferenceTable::apply`] is then a single pass over the table.
//!
//! "Nearest" is measured along the surface (shortest paths on the mesh's edge graph),
//! never straight through the mouth, and only among compatible vertices: on the same
//! side of the lip line and of each lid line (edges that cross those lines are cut from
//! the graph too), and — for a vertex of a region family with its own controls (the
//! lips, each eye, each brow, the nose) — within that family. So an upper-lip vertex
//! never follows the lower lip. Anchors (the scalp, the neck) are fixed control
//! vertices that never move.
//!
//! Because the weights sum to one, the paper's growth copies motion outward unchanged
//! until it meets an anchor: a smile would slide the whole cheek. So skin between
//! regions (a [`VertexClass::fade`] vertex) also carries a fade, an extension of the
//! paper: with `d_m` its geodesic distance to the nearest vertex that moves with a
//! region and `d_a` to the nearest anchor, its share of the motion is
//! `g = d_a / (d_a + d_m)`; a fading vertex of a region family measures `d_m` to its
//! region's drivers and `d_a` to the region's border (anchors and any vertex outside
//! the region), so a region's motion ends at its border, as the paper's regions
//! bound the influence of their control points; and the table stores `g_i / Σⱼ ω_ij g_j` per vertex so that
//! the neighbours' own fades are not counted twice. The weights themselves stay the
//! paper's.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::Vec3;

/// The paper's bound: "less than 10 nearest feature points".
pub const MAX_NEIGHBOURS: usize = 9;

/// Neighbours farther than this multiple of the nearest one's distance are not used.
///
/// The paper's inverse-order weights give the nearest of `N` neighbours the weight
/// `d_N / Σd`, so one near control among far anchors would get little weight and a
/// vertex beside a moving feature would barely move. Keeping the neighbourhood local
/// (the paper: "the newly added feature points will influence the non-feature points
/// of the local region") keeps the weights meaningful.
pub const RADIUS_FACTOR: f32 = 2.0;

/// How many vertices a neighbour search visits at most before it settles for what it
/// found.
const SEARCH_LIMIT: usize = 600;

/// What a vertex does during the inference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Moved directly each frame (feature and lid vertices); the inference grows from
    /// these.
    Control,
    /// Never moves with the expression (scalp, neck, back of the head).
    Anchor,
    /// Moved by the inference from its neighbours.
    Inferred,
    /// Not part of the inference (eyeballs, turned rigidly by the gaze).
    Excluded,
}

/// Which side of a horizontal feature line a vertex lies on; vertices off the line's
/// area have none.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LineSide {
    /// Not near the line.
    #[default]
    None,
    /// Above it (smaller model `y`).
    Upper,
    /// Below it.
    Lower,
}

impl LineSide {
    fn opposite(self, other: LineSide) -> bool {
        matches!(
            (self, other),
            (LineSide::Upper, LineSide::Lower) | (LineSide::Lower, LineSide::Upper)
        )
    }
}

/// The per-vertex facts the table is built from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexClass {
    /// The vertex's role.
    pub role: Role,
    /// The region family whose vertices alone may drive this one, or `None` for a
    /// region without controls of its own (cheeks, chin, forehead), which may follow
    /// any compatible vertex.
    pub family: Option<u16>,
    /// Side of the lip line.
    pub lip: LineSide,
    /// Side of each eye's lid line, `[right, left]`.
    pub lids: [LineSide; 2],
    /// Whether the motion fades between what drives this vertex and the anchors (see
    /// [`InferenceTable`]): true for skin between regions (cheeks, forehead), false for
    /// vertices that move with their region (lips, lids, brows, the chin with the jaw).
    pub fade: bool,
}

impl VertexClass {
    /// Whether `j` may drive `self` (and an edge between them may be walked) as far as
    /// the lip and lid lines are concerned.
    fn same_sides(&self, other: &VertexClass) -> bool {
        !self.lip.opposite(other.lip)
            && !self.lids[0].opposite(other.lids[0])
            && !self.lids[1].opposite(other.lids[1])
    }
}

/// Why a table could not be built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum InferenceError {
    /// Positions and classes differ in length.
    #[error("{positions} vertex positions but {classes} vertex classes")]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of classes.
        classes: usize,
    },
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle} names vertex {vertex}, but the mesh has {len} vertices")]
    BadIndex {
        /// The triangle.
        triangle: usize,
        /// The vertex index it names.
        vertex: u32,
        /// Number of vertices.
        len: usize,
    },
    /// A vertex position is not finite.
    #[error("vertex {0} has a non-finite position")]
    NonFinite(usize),
    /// The neighbour count is 0 or above [`MAX_NEIGHBOURS`].
    #[error("{0} neighbours asked for; the inference uses 1 to {MAX_NEIGHBOURS}")]
    Neighbours(usize),
}

/// The precomputed inference: for each inferred vertex, in processing order, its
/// neighbours and weights.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InferenceTable {
    /// Inferred vertices in processing order.
    targets: Vec<u32>,
    /// `starts[k]..starts[k + 1]` indexes `neighbours` and `weights` of `targets[k]`.
    starts: Vec<u32>,
    neighbours: Vec<u32>,
    weights: Vec<f32>,
    /// Per target, the fade factor `g_i / Σ ω_ij g_j` (1 for vertices that do not fade).
    fades: Vec<f32>,
    /// Inferred vertices no control could reach: they stay put, like anchors.
    unreached: usize,
}

#[derive(Clone, Copy, PartialEq)]
struct Item(f32, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    // A min-heap on distance, ties broken by index for determinism.
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

/// The paper's inverse-order weights for distances sorted ascending:
/// `ω_j = d_{N+1−j} / Σ d`. They sum to one; when every distance is zero they are
/// uniform.
pub fn inverse_order_weights(sorted_distances: &[f32]) -> Vec<f32> {
    let n = sorted_distances.len();
    let sum: f32 = sorted_distances.iter().sum();
    if sum.is_nan() || sum <= 0.0 {
        return vec![1.0 / n.max(1) as f32; n];
    }
    (0..n).map(|j| sorted_distances[n - 1 - j] / sum).collect()
}

/// The mesh's edge graph with the edges that cross a lip or lid line cut.
fn graph(positions: &[Vec3], triangles: &[[u32; 3]], classes: &[VertexClass]) -> Vec<Vec<(u32, f32)>> {
    let mut adj: Vec<Vec<(u32, f32)>> = vec![Vec::new(); positions.len()];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if a == b || !classes[a].same_sides(&classes[b]) {
                continue;
            }
            if classes[a].role == Role::Excluded || classes[b].role == Role::Excluded {
                continue;
            }
            let d = positions[a].distance(positions[b]);
            if !adj[a].iter().any(|&(n, _)| n as usize == b) {
                adj[a].push((b as u32, d));
                adj[b].push((a as u32, d));
            }
        }
    }
    adj
}

/// Multi-source shortest path lengths on the graph.
fn distances_from(adj: &[Vec<(u32, f32)>], sources: impl Iterator<Item = usize>) -> Vec<f32> {
    let mut dist = vec![f32::INFINITY; adj.len()];
    let mut heap = BinaryHeap::new();
    for s in sources {
        dist[s] = 0.0;
        heap.push(Item(0.0, s as u32));
    }
    while let Some(Item(d, v)) = heap.pop() {
        if d > dist[v as usize] {
            continue;
        }
        for &(u, w) in &adj[v as usize] {
            let nd = d + w;
            if nd < dist[u as usize] {
                dist[u as usize] = nd;
                heap.push(Item(nd, u));
            }
        }
    }
    dist
}

impl InferenceTable {
    /// Build the table of a mesh: processing order by geodesic distance from the
    /// control vertices, then for each inferred vertex its `neighbours` nearest
    /// compatible vertices that are animated before it, with the paper's weights.
    ///
    /// # Errors
    /// [`InferenceError`] when the inputs disagree in length, a triangle index is out of
    /// range, a position is not finite or `neighbours` is not in `1..=9`.
    pub fn build(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        classes: &[VertexClass],
        neighbours: usize,
    ) -> Result<InferenceTable, InferenceError> {
        let n = positions.len();
        if classes.len() != n {
            return Err(InferenceError::LengthMismatch {
                positions: n,
                classes: classes.len(),
            });
        }
        if !(1..=MAX_NEIGHBOURS).contains(&neighbours) {
            return Err(InferenceError::Neighbours(neighbours));
        }
        for (ti, t) in triangles.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= n) {
                return Err(InferenceError::BadIndex {
                    triangle: ti,
                    vertex: v,
                    len: n,
                });
            }
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(InferenceError::NonFinite(i));
        }
        let adj = graph(positions, triangles, classes);

        // Processing order: multi-source Dijkstra from the controls.
        let mut dist = vec![f32::INFINITY; n];
        let mut heap = BinaryHeap::new();
        for (i, c) in classes.iter().enumerate() {
            if c.role == Role::Control {
                dist[i] = 0.0;
                heap.push(Item(0.0, i as u32));
            }
        }
        let mut rank = vec![u32::MAX; n];
        let mut order = Vec::new();
        while let Some(Item(d, v)) = heap.pop() {
            let v = v as usize;
            if d > dist[v] || rank[v] != u32::MAX {
                continue;
            }
            if classes[v].role == Role::Inferred {
                rank[v] = order.len() as u32;
                order.push(v as u32);
            } else {
                rank[v] = 0;
            }
            for &(u, w) in &adj[v] {
                let nd = d + w;
                if nd < dist[u as usize] {
                    dist[u as usize] = nd;
                    heap.push(Item(nd, u));
                }
            }
        }

        // The fade share g of every vertex. Free skin fades between whatever moves
        // with a region and the anchors; a region's own vertices fade between the
        // region's drivers and its border (anchors and every vertex outside it).
        let mut share: Vec<f32> = classes
            .iter()
            .map(|c| match c.role {
                Role::Anchor | Role::Excluded => 0.0,
                _ => 1.0,
            })
            .collect();
        let mut groups: Vec<Option<u16>> = classes.iter().filter(|c| c.fade).map(|c| c.family).collect();
        groups.sort_unstable();
        groups.dedup();
        for group in groups {
            let drives = |c: &VertexClass| {
                (c.role == Role::Control || (c.role == Role::Inferred && !c.fade))
                    && (group.is_none() || c.family == group)
            };
            let stops = |c: &VertexClass| {
                c.role == Role::Anchor || (group.is_some() && c.role != Role::Excluded && c.family != group)
            };
            let d_m = distances_from(&adj, (0..n).filter(|&i| drives(&classes[i])));
            let d_a = distances_from(&adj, (0..n).filter(|&i| stops(&classes[i])));
            for i in 0..n {
                let c = classes[i];
                if c.role == Role::Inferred && c.fade && c.family == group && d_a[i].is_finite() {
                    let total = d_a[i] + d_m[i];
                    share[i] = if total > 0.0 && total.is_finite() {
                        d_a[i] / total
                    } else {
                        0.0
                    };
                }
            }
        }

        let mut table = InferenceTable {
            starts: vec![0],
            ..Default::default()
        };
        let mut local = vec![f32::INFINITY; n];
        let mut touched = Vec::new();
        let mut stranded = Vec::new();
        for &v in &order {
            let vi = v as usize;
            let me = classes[vi];
            let animated_before = |j: usize| match classes[j].role {
                Role::Control | Role::Anchor => true,
                Role::Inferred => rank[j] < rank[vi],
                Role::Excluded => false,
            };
            let mut found = Vec::with_capacity(neighbours);
            for strict in [true, false] {
                found.clear();
                let mut heap = BinaryHeap::new();
                local[vi] = 0.0;
                touched.push(vi);
                heap.push(Item(0.0, v));
                let mut visited = 0;
                while let Some(Item(d, u)) = heap.pop() {
                    let ui = u as usize;
                    if d > local[ui] {
                        continue;
                    }
                    visited += 1;
                    if found
                        .first()
                        .is_some_and(|f: &(u32, f32)| d > RADIUS_FACTOR * f.1)
                    {
                        break;
                    }
                    if ui != vi && animated_before(ui) && me.same_sides(&classes[ui]) {
                        // Strictly, a region's vertex follows its region only; failing
                        // that, free skin and anchors too, never another region.
                        let theirs = classes[ui].family;
                        let family_ok =
                            me.family.is_none() || theirs == me.family || (!strict && theirs.is_none());
                        if family_ok {
                            found.push((ui as u32, d));
                            if found.len() == neighbours {
                                break;
                            }
                        }
                    }
                    if visited >= SEARCH_LIMIT {
                        break;
                    }
                    for &(w, len) in &adj[ui] {
                        let nd = d + len;
                        if nd < local[w as usize] {
                            if local[w as usize].is_infinite() {
                                touched.push(w as usize);
                            }
                            local[w as usize] = nd;
                            heap.push(Item(nd, w));
                        }
                    }
                }
                for &t in &touched {
                    local[t] = f32::INFINITY;
                }
                touched.clear();
                if !found.is_empty() {
                    break;
                }
            }
            if found.is_empty() {
                stranded.push(vi);
                continue;
            }
            let d: Vec<f32> = found.iter().map(|f| f.1).collect();
            let w = inverse_order_weights(&d);
            let fade = if me.fade {
                let denom: f32 = found.iter().zip(&w).map(|(f, w)| w * share[f.0 as usize]).sum();
                // At most 1, so that no vertex moves more than its neighbours: the
                // per-frame motion bound of the concealment carries over to every vertex.
                if denom > 1e-6 {
                    (share[vi] / denom).min(1.0)
                } else {
                    0.0
                }
            } else {
                1.0
            };
            table.targets.push(v);
            table.fades.push(fade);
            table.neighbours.extend(found.iter().map(|f| f.0));
            table.weights.extend(w);
            table.starts.push(table.neighbours.len() as u32);
        }
        // Inferred vertices on a surface no control reaches (a separate mouth cavity,
        // a loose vertex), or with no compatible vertex along the surface within the
        // search: no usable path exists, so they follow their
        // nearest compatible animated vertices in space, with the same weights.
        let tabled: Vec<bool> = {
            let mut t = vec![false; n];
            for &v in &table.targets {
                t[v as usize] = true;
            }
            t
        };
        let animated = |j: usize| matches!(classes[j].role, Role::Control | Role::Anchor) || tabled[j];
        stranded.extend((0..n).filter(|&i| classes[i].role == Role::Inferred && rank[i] == u32::MAX));
        for vi in stranded {
            let me = classes[vi];
            let mut found: Vec<(u32, f32)> = (0..n)
                .filter(|&j| j != vi && animated(j) && me.same_sides(&classes[j]))
                .filter(|&j| {
                    let theirs = classes[j].family;
                    me.family.is_none() || theirs == me.family || theirs.is_none()
                })
                .map(|j| (j as u32, positions[vi].distance(positions[j])))
                .collect();
            if found.is_empty() {
                table.unreached += 1;
                continue;
            }
            found.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let nearest = found[0].1;
            found.truncate(neighbours);
            found.retain(|f| f.1 <= RADIUS_FACTOR * nearest.max(1e-6));
            let d: Vec<f32> = found.iter().map(|f| f.1).collect();
            table.targets.push(vi as u32);
            table.fades.push(1.0);
            table.neighbours.extend(found.iter().map(|f| f.0));
            table.weights.extend(inverse_order_weights(&d));
            table.starts.push(table.neighbours.len() as u32);
        }
        Ok(table)
    }

    /// Infer the displacements of the table's vertices in place. The caller has set
    /// the controls' displacements and zeroed the anchors'; every other entry of
    /// `displacements` the table touches is overwritten.
    ///
    /// # Panics
    /// If `displacements` is shorter than the mesh the table was built for.
    #[inline]
    pub fn apply(&self, displacements: &mut [Vec3]) {
        for (k, &t) in self.targets.iter().enumerate() {
            let (a, b) = (self.starts[k] as usize, self.starts[k + 1] as usize);
            let mut acc = Vec3::ZERO;
            for (&j, &w) in self.neighbours[a..b].iter().zip(&self.weights[a..b]) {
                acc += w * displacements[j as usize];
            }
            displacements[t as usize] = acc * self.fades[k];
        }
    }

    /// Number of inferred vertices in the table.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the table infers nothing.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Inferred vertices that no control reaches; they do not move.
    pub fn unreached(&self) -> usize {
        self.unreached
    }

    /// The entries in processing order: vertex, neighbours, weights, fade factor.
    pub fn entries(&self) -> impl Iterator<Item = (u32, &[u32], &[f32], f32)> {
        self.targets.iter().enumerate().map(|(k, &t)| {
            let (a, b) = (self.starts[k] as usize, self.starts[k + 1] as usize);
            (t, &self.neighbours[a..b], &self.weights[a..b], self.fades[k])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat grid in the model's x–y plane with a horizontal slit (the "mouth")
    /// through its middle row of edges, controls on both lips of the slit, the border
    /// anchored.
    struct Grid {
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        classes: Vec<VertexClass>,
        w: usize,
    }

    fn grid(w: usize, h: usize) -> Grid {
        let mut positions = Vec::new();
        let mut classes = Vec::new();
        let mid = h / 2;
        // Two rows of vertices at the same height `mid`: the upper lip's edge and the
        // lower lip's, joined only at the corners (x = 0 and x = w - 1).
        let row_of = |r: usize| if r <= mid { r as f32 } else { (r - 1) as f32 };
        for r in 0..=h {
            for c in 0..w {
                positions.push(Vec3::new(c as f32, row_of(r), 0.0));
                let border = c == 0 || c == w - 1 || r == 0 || r == h;
                let lip = if r <= mid {
                    LineSide::Upper
                } else {
                    LineSide::Lower
                };
                classes.push(VertexClass {
                    role: if border { Role::Anchor } else { Role::Inferred },
                    family: None,
                    lip: if border { LineSide::None } else { lip },
                    lids: [LineSide::None; 2],
                    fade: true,
                });
            }
        }
        let idx = |r: usize, c: usize| (r * w + c) as u32;
        let mut triangles = Vec::new();
        for r in 0..h {
            for c in 0..w - 1 {
                if r == mid && c > 0 && c < w - 2 {
                    continue; // the slit: rows mid and mid + 1 join only at the ends
                }
                triangles.push([idx(r, c), idx(r + 1, c), idx(r, c + 1)]);
                triangles.push([idx(r, c + 1), idx(r + 1, c), idx(r + 1, c + 1)]);
            }
        }
        Grid {
            positions,
            triangles,
            classes,
            w,
        }
    }

    #[test]
    fn weights_are_the_papers_and_sum_to_one() {
        let w = inverse_order_weights(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(w, vec![0.4, 0.3, 0.2, 0.1]);
        assert!((inverse_order_weights(&[0.5, 0.7]).iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert_eq!(inverse_order_weights(&[0.0, 0.0]), vec![0.5, 0.5]);
        let g = grid(21, 20);
        let mut classes = g.classes.clone();
        classes[5 * g.w + 10].role = Role::Control;
        let t = InferenceTable::build(&g.positions, &g.triangles, &classes, 9).unwrap();
        assert!(!t.is_empty());
        for (v, n, w, _) in t.entries() {
            assert!(n.len() <= MAX_NEIGHBOURS && !n.is_empty(), "vertex {v}");
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "vertex {v}: {w:?}");
            assert!(w.windows(2).all(|p| p[0] >= p[1]), "nearest weighs most: {w:?}");
        }
    }

    #[test]
    fn a_vertex_beside_a_moved_feature_moves_most_and_a_far_one_least() {
        let g = grid(31, 30);
        let mut classes = g.classes.clone();
        let feature = 6 * g.w + 15;
        classes[feature].role = Role::Control;
        let t = InferenceTable::build(&g.positions, &g.triangles, &classes, 6).unwrap();
        let mut d = vec![Vec3::ZERO; g.positions.len()];
        d[feature] = Vec3::new(0.0, 3.0, 0.0);
        t.apply(&mut d);
        let beside = d[6 * g.w + 16].length();
        let near = d[8 * g.w + 15].length();
        let far = d[3 * g.w + 3].length();
        assert!(beside > near && near > far, "{beside} {near} {far}");
        assert!(beside > 1.0 && far < 0.5, "{beside} {far}");
    }

    #[test]
    fn an_upper_lip_vertex_never_follows_the_lower_lip() {
        let g = grid(31, 30);
        let mid = 15;
        let mut classes = g.classes.clone();
        let upper_feature = mid * g.w + 15;
        let lower_feature = (mid + 1) * g.w + 15;
        classes[upper_feature].role = Role::Control;
        classes[lower_feature].role = Role::Control;
        let t = InferenceTable::build(&g.positions, &g.triangles, &classes, 9).unwrap();
        // The jaw drops: only the lower lip's feature moves.
        let mut d = vec![Vec3::ZERO; g.positions.len()];
        d[lower_feature] = Vec3::new(0.0, 10.0, 0.0);
        t.apply(&mut d);
        for r in 1..=mid {
            for c in 1..g.w - 1 {
                assert_eq!(
                    d[r * g.w + c],
                    Vec3::ZERO,
                    "upper vertex ({r}, {c}) followed the lower lip"
                );
            }
        }
        assert!(
            d[(mid + 1) * g.w + 14].y > 3.0,
            "the lower lip beside the feature moves"
        );
        // Straight-line nearest would cross the slit: the vertex right above the moved
        // feature is 0 units away in the plane, yet it stays.
        assert_eq!(g.positions[upper_feature], g.positions[lower_feature]);
        // Without the side labels the walk around the mouth corners lets the lower lip
        // pull the upper one: the labels are what keeps it still.
        let mut unlabelled = classes.clone();
        for c in &mut unlabelled {
            c.lip = LineSide::None;
        }
        let t = InferenceTable::build(&g.positions, &g.triangles, &unlabelled, 9).unwrap();
        let mut d = vec![Vec3::ZERO; g.positions.len()];
        d[lower_feature] = Vec3::new(0.0, 10.0, 0.0);
        t.apply(&mut d);
        let moved = (1..=mid)
            .flat_map(|r| (1..g.w - 1).map(move |c| (r, c)))
            .any(|(r, c)| d[r * g.w + c].y > 0.0);
        assert!(moved);
    }

    #[test]
    fn bad_input_is_an_error() {
        let g = grid(5, 4);
        assert!(matches!(
            InferenceTable::build(&g.positions, &g.triangles, &g.classes[1..], 3),
            Err(InferenceError::LengthMismatch { .. })
        ));
        assert!(matches!(
            InferenceTable::build(&g.positions, &[[0, 1, 999]], &g.classes, 3),
            Err(InferenceError::BadIndex { .. })
        ));
        assert!(matches!(
            InferenceTable::build(&g.positions, &g.triangles, &g.classes, 10),
            Err(InferenceError::Neighbours(10))
        ));
        let mut p = g.positions.clone();
        p[3].x = f32::NAN;
        assert!(matches!(
            InferenceTable::build(&p, &g.triangles, &g.classes, 3),
            Err(InferenceError::NonFinite(3))
        ));
    }
}
