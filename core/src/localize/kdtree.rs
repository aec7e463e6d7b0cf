//! An exact k-d tree over dense signal vectors, for maps of few beacons (every fingerprint a point in
//! `D <= MAX_DIMENSIONS` dimensions, a beacon not heard at the floor value), where the inverted index has
//! little to prune: when every fingerprint hears every beacon, each beacon's list is the whole map.
//!
//! Built by splitting on the dimension of widest spread (measured on a sample of a large node) at its
//! median, down to leaves of at most [`LEAF`] points, stored in tree order so that a leaf's points are
//! contiguous. A search descends to the query's leaf, then visits the far side of a split only while the
//! squared distance from the query to that side's box (Arya and Mount's incremental distance: the sum over
//! dimensions of the squared gap to the nearest split crossed) is below the k-th best squared distance.

/// The most beacons a map may have for the tree to be used.
pub const MAX_DIMENSIONS: usize = 16;
const LEAF: usize = 24;
/// Above this many points, a node's spread is measured on a strided sample of this many.
const SPREAD_SAMPLE: usize = 512;

#[derive(Debug, Clone, Copy)]
enum Node {
    Leaf {
        from: u32,
        to: u32,
    },
    /// The left child is the next node; the right one is `right`.
    Split {
        dim: u8,
        at: f32,
        right: u32,
    },
}

#[derive(Debug, Clone)]
pub(super) struct KdTree {
    dims: usize,
    /// Point `i` (in tree order) is `coords[i * dims..(i + 1) * dims]`; `index[i]` its fingerprint.
    coords: Vec<f32>,
    index: Vec<u32>,
    nodes: Vec<Node>,
}

/// Receives the points a search meets and keeps the `k` best.
pub(super) trait Collector {
    fn offer(&mut self, fingerprint: usize, distance_sq: f64);
    /// The k-th best squared distance so far (infinite until k are known).
    fn worst(&self) -> f64;
}

impl KdTree {
    /// A tree of `points` (`dims` coordinates each, flat), fingerprint `i` being point `i`.
    pub fn new(dims: usize, points: &[f32]) -> Self {
        let n = points.len().checked_div(dims).unwrap_or(0);
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF + 1);
        let mut keys = Vec::with_capacity(n);
        build(points, dims, &mut order, 0, &mut nodes, &mut keys);
        let mut coords = Vec::with_capacity(n * dims);
        for &i in &order {
            coords.extend_from_slice(&points[i as usize * dims..(i as usize + 1) * dims]);
        }
        Self { dims, coords, index: order, nodes }
    }

    /// Offers to `best` every point that could be among its `k` nearest to `q` (`dims` coordinates).
    pub fn search(&self, q: &[f64], best: &mut impl Collector) {
        if self.nodes.is_empty() {
            return;
        }
        let mut offsets = [0.0f64; MAX_DIMENSIONS];
        self.visit(0, q, 0.0, &mut offsets, best);
    }

    /// Visits the subtree `node`, whose box is `box_sq` (squared) from `q`, `offsets` its per-dimension gaps.
    fn visit(
        &self,
        node: usize,
        q: &[f64],
        box_sq: f64,
        offsets: &mut [f64; MAX_DIMENSIONS],
        best: &mut impl Collector,
    ) {
        match self.nodes[node] {
            Node::Leaf { from, to } => {
                let points = &self.coords[from as usize * self.dims..to as usize * self.dims];
                let mut worst = best.worst();
                for (i, p) in points.chunks_exact(self.dims).enumerate() {
                    let d: f64 = p.iter().zip(q).map(|(&a, &b)| (f64::from(a) - b) * (f64::from(a) - b)).sum();
                    if d <= worst {
                        best.offer(self.index[from as usize + i] as usize, d);
                        worst = best.worst();
                    }
                }
            }
            Node::Split { dim, at, right } => {
                let dim = usize::from(dim);
                let gap = q[dim] - f64::from(at);
                let (near, far) = if gap < 0.0 { (node + 1, right as usize) } else { (right as usize, node + 1) };
                self.visit(near, q, box_sq, offsets, best);
                let old = offsets[dim];
                let far_sq = box_sq - old * old + gap * gap;
                if far_sq <= best.worst() {
                    offsets[dim] = gap;
                    self.visit(far, q, far_sq, offsets, best);
                    offsets[dim] = old;
                }
            }
        }
    }
}

/// Builds the subtree of `order[..]` (whose first point is point `start` of the final order), its nodes
/// in depth-first order; `keys` is scratch.
fn build(
    points: &[f32],
    dims: usize,
    order: &mut [u32],
    start: usize,
    nodes: &mut Vec<Node>,
    keys: &mut Vec<(f32, u32)>,
) {
    if order.len() <= LEAF {
        nodes.push(Node::Leaf { from: start as u32, to: (start + order.len()) as u32 });
        return;
    }
    let row = |i: u32| &points[i as usize * dims..(i as usize + 1) * dims];
    let step = order.len().div_ceil(SPREAD_SAMPLE);
    let mut lo = [f32::INFINITY; MAX_DIMENSIONS];
    let mut hi = [f32::NEG_INFINITY; MAX_DIMENSIONS];
    for &i in order.iter().step_by(step) {
        for (d, &v) in row(i).iter().enumerate() {
            lo[d] = lo[d].min(v);
            hi[d] = hi[d].max(v);
        }
    }
    let dim = (0..dims).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    // Select on contiguous keys rather than through the order's indirection.
    keys.clear();
    keys.extend(order.iter().map(|&i| (points[i as usize * dims + dim], i)));
    let mid = order.len() / 2;
    keys.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0));
    let at = keys[mid].0;
    for (o, &(_, i)) in order.iter_mut().zip(keys.iter()) {
        *o = i;
    }
    let id = nodes.len();
    nodes.push(Node::Leaf { from: 0, to: 0 }); // replaced below
    let (left_half, right_half) = order.split_at_mut(mid);
    build(points, dims, left_half, start, nodes, keys);
    let right = nodes.len() as u32;
    build(points, dims, right_half, start + mid, nodes, keys);
    nodes[id] = Node::Split { dim: dim as u8, at, right };
}
