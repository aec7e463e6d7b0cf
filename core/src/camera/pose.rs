//! The camera's position and heading from the lamps a photo shows, as Luxapose does: each lamp named by
//! its decoded ID has a known position, and its centre in the photo is its angle of arrival through a
//! pinhole of focal length `f` pixels. With three or more lamps the six unknowns (position, and the
//! rotation as a rotation vector) are fitted by Levenberg-Marquardt to the lamps' reprojection error,
//! started from the camera facing the ceiling below the lamps' centroid at four headings. The lamps are
//! overhead: a pose above any of them is refused. Lamps in one plane seen from below look, in a mirrored
//! photo, exactly as from above; so the photo is tried mirrored too, and a pose that fits only mirrored says
//! so (a photo stored transposed, or a survey whose x and y are swapped).
//!
//! Camera frame: `x` along the photo's rows to the right, `y` down the photo, `z` out of the lens. A world
//! point `p` is at `R (p - c)` in it and appears at `(cx + f x / z, cy + f y / z)`.

use image::GrayImage;

use super::Rect;

/// The fewest lamps a position needs.
pub const MIN_LAMPS: usize = 3;

/// A lamp seen in a photo: where it is in the world and where its centre lies in the photo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeenLamp {
    pub world_m: [f64; 3],
    pub pixel: [f64; 2],
}

/// The camera's pose from the lamps.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraPose {
    pub position_m: [f64; 3],
    /// The azimuth of the photo's top edge (the camera's `-y` axis) in the world, degrees from `+x` towards
    /// `+y`: where the phone's top pointed.
    pub heading_deg: f64,
    /// How far the lens axis is tilted from straight up, degrees.
    pub tilt_deg: f64,
    /// The RMS distance between where the lamps are seen and where the pose puts them, pixels.
    pub rms_px: f64,
    /// The lamps fit only with the photo mirrored left to right.
    pub mirrored: bool,
}

/// Why no pose was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{0} lamps in view with known positions; a position needs at least 3")]
    TooFewLamps(usize),
    #[error("the lamps' positions and where they are seen do not fit one camera (residual {0:.0} px)")]
    NoFit(f64),
}

/// The intensity-weighted centre of a lamp's region: pixels brighter than the region's border (its median),
/// weighed by how much.
pub fn lamp_centre(image: &GrayImage, rect: Rect) -> [f64; 2] {
    let (x1, y1) = ((rect.x + rect.w).min(image.width() as usize), (rect.y + rect.h).min(image.height() as usize));
    let level = |x: usize, y: usize| f64::from(image.get_pixel(x as u32, y as u32).0[0]);
    let mut border: Vec<f64> = Vec::new();
    for x in rect.x..x1 {
        border.extend([level(x, rect.y), level(x, y1.saturating_sub(1).max(rect.y))]);
    }
    for y in rect.y..y1 {
        border.extend([level(rect.x, y), level(x1.saturating_sub(1).max(rect.x), y)]);
    }
    border.sort_unstable_by(f64::total_cmp);
    let background = border.get(border.len() / 2).copied().unwrap_or(0.0);
    let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
    for y in rect.y..y1 {
        for x in rect.x..x1 {
            let w = (level(x, y) - background).max(0.0);
            sx += w * (x as f64 + 0.5);
            sy += w * (y as f64 + 0.5);
            sw += w;
        }
    }
    if sw > 0.0 {
        [sx / sw, sy / sw]
    } else {
        [rect.x as f64 + rect.w as f64 / 2.0, rect.y as f64 + rect.h as f64 / 2.0]
    }
}

/// The pose of a camera of focal length `focal_px`, its principal point at `centre_px`, that sees `lamps`.
pub fn solve(lamps: &[SeenLamp], focal_px: f64, centre_px: [f64; 2]) -> Result<CameraPose, PoseError> {
    if lamps.len() < MIN_LAMPS {
        return Err(PoseError::TooFewLamps(lamps.len()));
    }
    let n = lamps.len() as f64;
    let centroid = [0, 1, 2].map(|k| lamps.iter().map(|l| l.world_m[k]).sum::<f64>() / n);
    // The distance to the lamps from their spread: world spread over image spread, times f.
    let spread_world = lamps.iter().map(|l| dist2(&l.world_m[..2], &centroid[..2])).sum::<f64>().sqrt();
    let pixel_mean = [0, 1].map(|k| lamps.iter().map(|l| l.pixel[k]).sum::<f64>() / n);
    let spread_px = lamps.iter().map(|l| dist2(&l.pixel, &pixel_mean)).sum::<f64>().sqrt().max(1.0);
    let distance = (focal_px * spread_world / spread_px).clamp(0.1, 1e4);
    let mut best: Option<([f64; 6], f64, bool)> = None;
    for mirrored in [false, true] {
        let seen: Vec<SeenLamp> = lamps
            .iter()
            .map(|l| SeenLamp {
                pixel: if mirrored { [2.0 * centre_px[0] - l.pixel[0], l.pixel[1]] } else { l.pixel },
                ..*l
            })
            .collect();
        for quarter in 0..4 {
            // Facing up: camera z = world +z, turned about it by the heading guess. A camera facing up with x
            // along world x has y = z x x = world +y.
            let yaw = f64::from(quarter) * std::f64::consts::FRAC_PI_2;
            let start = [centroid[0], centroid[1], centroid[2] - distance, 0.0, 0.0, yaw];
            let (params, cost) = levenberg_marquardt(&seen, focal_px, centre_px, start);
            if best.is_none_or(|(_, c, _)| cost < c) {
                best = Some((params, cost, mirrored));
            }
        }
    }
    let (params, cost, mirrored) = best.ok_or(PoseError::TooFewLamps(0))?;
    let rms_px = (cost / n).sqrt();
    // A pose that misses by a tenth of the lamps' spread in the photo is no pose.
    if !rms_px.is_finite() || rms_px > 0.1 * spread_px.max(10.0) {
        return Err(PoseError::NoFit(rms_px));
    }
    let r = rotation(&params[3..6]);
    // Rows of R are the camera axes in world coordinates.
    let up_photo = [-r[1][0], -r[1][1], -r[1][2]];
    let heading_deg = up_photo[1].atan2(up_photo[0]).to_degrees();
    let tilt_deg = r[2][2].clamp(-1.0, 1.0).acos().to_degrees();
    Ok(CameraPose { position_m: [params[0], params[1], params[2]], heading_deg, tilt_deg, rms_px, mirrored })
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Rodrigues: the rotation matrix of a rotation vector. Row `i` is camera axis `i` in world coordinates;
/// parameters `[rx, ry, rz]` with `rz` about world z first for the heading guesses.
fn rotation(v: &[f64]) -> [[f64; 3]; 3] {
    let theta = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if theta < 1e-12 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = [v[0] / theta, v[1] / theta, v[2] / theta];
    let (s, c) = theta.sin_cos();
    let t = 1.0 - c;
    [
        [c + k[0] * k[0] * t, k[0] * k[1] * t - k[2] * s, k[0] * k[2] * t + k[1] * s],
        [k[1] * k[0] * t + k[2] * s, c + k[1] * k[1] * t, k[1] * k[2] * t - k[0] * s],
        [k[2] * k[0] * t - k[1] * s, k[2] * k[1] * t + k[0] * s, c + k[2] * k[2] * t],
    ]
}

/// Each lamp's reprojection error (u, v), pixels; a lamp behind the camera, or not above it, costs a large
/// error.
fn residuals(lamps: &[SeenLamp], f: f64, centre: [f64; 2], p: &[f64; 6], out: &mut Vec<f64>) {
    out.clear();
    let r = rotation(&p[3..6]);
    for lamp in lamps {
        let d = [lamp.world_m[0] - p[0], lamp.world_m[1] - p[1], lamp.world_m[2] - p[2]];
        let cam = [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2]);
        if cam[2] <= 1e-6 || d[2] <= 0.0 {
            out.extend([1e4, 1e4]);
            continue;
        }
        out.push(centre[0] + f * cam[0] / cam[2] - lamp.pixel[0]);
        out.push(centre[1] + f * cam[1] / cam[2] - lamp.pixel[1]);
    }
}

/// Levenberg-Marquardt on the six pose parameters with a numerical Jacobian; the parameters and the sum
/// of squared residuals.
fn levenberg_marquardt(lamps: &[SeenLamp], f: f64, centre: [f64; 2], start: [f64; 6]) -> ([f64; 6], f64) {
    let mut p = start;
    let mut r = Vec::new();
    let mut trial = Vec::new();
    residuals(lamps, f, centre, &p, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let m = r.len();
    let mut jac = vec![[0.0f64; 6]; m];
    for _ in 0..200 {
        for k in 0..6 {
            let h = if k < 3 { 1e-6 * (1.0 + p[k].abs()) } else { 1e-7 };
            let mut q = p;
            q[k] += h;
            residuals(lamps, f, centre, &q, &mut trial);
            for (row, (a, b)) in jac.iter_mut().zip(trial.iter().zip(&r)) {
                row[k] = (a - b) / h;
            }
        }
        let mut jtj = [[0.0f64; 6]; 6];
        let mut jtr = [0.0f64; 6];
        for (row, &res) in jac.iter().zip(&r) {
            for a in 0..6 {
                jtr[a] += row[a] * res;
                for b in 0..6 {
                    jtj[a][b] += row[a] * row[b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for (i, row) in a.iter_mut().enumerate() {
                row[i] += lambda * (jtj[i][i] + 1e-9);
            }
            let Some(step) = solve6(a, jtr.map(|v| -v)) else { break };
            let mut q = p;
            for k in 0..6 {
                q[k] += step[k];
            }
            residuals(lamps, f, centre, &q, &mut trial);
            let c: f64 = trial.iter().map(|v| v * v).sum();
            if c < cost {
                let done = cost - c < 1e-12 * cost.max(1e-12);
                p = q;
                cost = c;
                std::mem::swap(&mut r, &mut trial);
                lambda = (lambda / 3.0).max(1e-12);
                improved = !done;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    (p, cost)
}

/// Gaussian elimination with partial pivoting on a 6 x 6 system.
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for col in 0..6 {
        let pivot = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col];
        for row in col + 1..6 {
            let k = a[row][col] / pivot_row[col];
            for (v, &p) in a[row].iter_mut().zip(&pivot_row).skip(col) {
                *v -= k * p;
            }
            b[row] -= k * b[col];
        }
    }
    let mut x = [0.0f64; 6];
    for row in (0..6).rev() {
        let s: f64 = (row + 1..6).map(|c| a[row][c] * x[c]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project(world: [f64; 3], c: [f64; 3], rv: [f64; 3], f: f64, centre: [f64; 2]) -> [f64; 2] {
        let r = rotation(&rv);
        let d = [world[0] - c[0], world[1] - c[1], world[2] - c[2]];
        let cam = [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2]);
        [centre[0] + f * cam[0] / cam[2], centre[1] + f * cam[1] / cam[2]]
    }

    #[test]
    fn a_tilted_turned_camera_is_found_within_a_centimetre() {
        let lamps_m =
            [[-0.36, 0.37, 2.46], [0.36, 0.37, 2.46], [0.36, -0.37, 2.46], [-0.36, -0.37, 2.46], [0.0, 0.0, 2.46]];
        let (f, centre) = (5620.0, [3856.0, 2176.0]);
        for (c, rv) in [
            ([0.3, -0.2, 0.1], [0.05, -0.08, 1.9]),
            ([-0.5, 0.8, 1.2], [0.15, 0.1, -2.6]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ] {
            let seen: Vec<SeenLamp> = lamps_m
                .iter()
                .enumerate()
                .map(|(k, &w)| {
                    let p = project(w, c, rv, f, centre);
                    // Half a pixel of error in where each lamp is seen.
                    SeenLamp { world_m: w, pixel: [p[0] + 0.5 * (k as f64 - 2.0).signum(), p[1] - 0.5] }
                })
                .collect();
            let pose = solve(&seen, f, centre).unwrap();
            let err = dist2(&pose.position_m, &c).sqrt();
            assert!(err < 0.01, "camera at {c:?} found at {:?} ({err} m)", pose.position_m);
            assert!(pose.rms_px < 1.0);
        }
        assert_eq!(solve(&[], 5620.0, centre), Err(PoseError::TooFewLamps(0)));
    }
}
