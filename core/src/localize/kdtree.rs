//! An exact k-d tree over dense signal vectors, for maps of few beacons (every fingerprint a point in
//! `D <= MAX_DIMENSIONS` dimensions, a beacon not heard at the floor value), where the inverted index has
//! little to prune: when every fingerprint hears every beacon, each beacon's list is the whole map.
//!
//! Built by splitting on the dimension of widest spread at its median, down to leaves of [`LEAF`] points.
//! A search descends to the query's leaf, then visits the far side of a split only while the squared gap to
//! the splitting plane is below the k-th best squared distance.

/// The most beacons a map may have for the tree to be used.
pub const MAX_DIMENSIONS: usize = 16;
const LEAF: usize = 8;

#[derive(Debug, Clone)]
enum Node {
    Leaf { from: u32, to: u32 },
    Split { dim: u8, at: f32, left: u32, right: u32 },
}

#[derive(Debug, Clone)]
pub(super) struct KdTree {
    dims: usize,
    /// Point `i` (in tree order) is `coords[i * dims..(i + 1) * dims]`; `index[i]` its fingerprint.
    coords: Vec<f32>,
    index: Vec<u32>,
    nodes: Vec<Node>,
}

impl KdTree {
    /// A tree of `points` (`dims` coordinates each, flat), fingerprint `i` being point `i`.
    pub fn new(dims: usize, points: &[f32]) -> Self {
        let n = points.len().checked_div(dims).unwrap_or(0);
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF + 1);
        build(points, dims, &mut order, 0, &mut nodes);
        let mut coords = Vec::with_capacity(n * dims);
        for &i in &order {
            coords.extend_from_slice(&points[i as usize * dims..(i as usize + 1) * dims]);
        }
        Self { dims, coords, index: order, nodes }
    }

    /// Offers every point that could be among the `k` nearest to `q` to `offer(fingerprint, d^2)`;
    /// `worst()` is the current k-th best squared distance (infinite until k are known).
    pub fn search(&self, q: &[f64], offer: &mut impl FnMut(usize, f64), worst: &impl Fn() -> f64) {
        if !self.nodes.is_empty() {
            self.visit(0, q, offer, worst);
        }
    }

    fn visit(&self, node: usize, q: &[f64], offer: &mut impl FnMut(usize, f64), worst: &impl Fn() -> f64) {
        match self.nodes[node] {
            Node::Leaf { from, to } => {
                for i in from as usize..to as usize {
                    let p = &self.coords[i * self.dims..(i + 1) * self.dims];
                    let d: f64 = p.iter().zip(q).map(|(&a, &b)| (f64::from(a) - b).powi(2)).sum();
                    offer(self.index[i] as usize, d);
                }
            }
            Node::Split { dim, at, left, right } => {
                let gap = q[usize::from(dim)] - f64::from(at);
                let (near, far) = if gap < 0.0 { (left, right) } else { (right, left) };
                self.visit(near as usize, q, offer, worst);
                if gap * gap <= worst() {
                    self.visit(far as usize, q, offer, worst);
                }
            }
        }
    }
}

/// Builds the subtree of `order[..]` (whose first point is point `start` of the final order) and returns its node.
fn build(points: &[f32], dims: usize, order: &mut [u32], start: usize, nodes: &mut Vec<Node>) -> u32 {
    let id = nodes.len() as u32;
    if order.len() <= LEAF {
        nodes.push(Node::Leaf { from: start as u32, to: (start + order.len()) as u32 });
        return id;
    }
    let coord = |i: u32, d: usize| points[i as usize * dims + d];
    let spread = |d: usize| {
        let (lo, hi) = order.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &i| {
            let v = coord(i, d);
            (lo.min(v), hi.max(v))
        });
        hi - lo
    };
    let dim = (0..dims).max_by(|&a, &b| spread(a).total_cmp(&spread(b))).unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| coord(a, dim).total_cmp(&coord(b, dim)));
    let at = coord(order[mid], dim);
    nodes.push(Node::Leaf { from: 0, to: 0 }); // replaced below
    let (left_half, right_half) = order.split_at_mut(mid);
    let left = build(points, dims, left_half, start, nodes);
    let right = build(points, dims, right_half, start + mid, nodes);
    nodes[id as usize] = Node::Split { dim: dim as u8, at, left, right };
    id
}
