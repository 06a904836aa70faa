//! The optical ruler of §2.4: a linear array of photocells across the robot's axis.

use crate::courses::{Course, RulerCache};
use crate::math::{Real, Vec2, clip, fast_floor};
use rand::Rng;
use rand_distr::StandardNormal;

/// Geometry and imperfections of one optical ruler.
///
/// The ruler is a segment perpendicular to the robot's axis `x1`, centred at distance `h`
/// ahead of the axle midpoint A, spanning `±half_length` along `y1` (to the left positive).
/// Its ideal signal is the signed distance `Δ` from its centre to where the painted line
/// crosses it ((4.6)–(4.7), corrected: the centre is `A + h (cos ψ, sin ψ)`); in the small-angle
/// limit on a straight line along `Ox`, `Δ = −(y + hψ)` for a robot at lateral offset `y`
/// (the paper's `Δ = y + h ψ` measures the robot from the line, ours the line from the robot,
/// so that `Δ > 0` means "the line is to the left").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RulerSpec {
    /// `h` (m): distance of the ruler's centre ahead of A along the robot's axis (may be negative).
    pub distance: Real,
    /// Half-length of the ruler (m): the line is lost when it crosses farther from the centre.
    pub half_length: Real,
    /// Number of photocells; the signal is quantized to the centre of the cell the line falls
    /// in. 0 means an ideal continuous sensor.
    pub cells: u32,
    /// Standard deviation of additive Gaussian noise (m), drawn each reading.
    pub noise_std: Real,
    /// Scale factor `k` of the reading (1 for an ideal sensor).
    pub scale: Real,
    /// Bias of the reading (m).
    pub bias: Real,
}

impl Default for RulerSpec {
    fn default() -> Self {
        RulerSpec { distance: 0.15, half_length: 0.08, cells: 128, noise_std: 0.0, scale: 1.0, bias: 0.0 }
    }
}

/// One reading of a ruler.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RulerReading {
    /// The measured signal (m), within `±half_length`; 0 when the line is not detected.
    pub signal: Real,
    /// Whether the painted line crosses the ruler.
    pub detected: bool,
    /// The exact, noise-free crossing offset (m) when detected.
    pub exact: Real,
}

impl RulerSpec {
    /// The centre of the ruler for a robot at A = `position` with heading `(sin ψ, cos ψ)`.
    #[inline]
    pub fn centre(&self, position: Vec2, sin_cos: (Real, Real)) -> Vec2 {
        position + Vec2::new(sin_cos.1, sin_cos.0) * self.distance
    }
}

/// A ruler in use: its spec with the cell geometry precomputed, so that a reading costs no
/// division.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ruler {
    spec: RulerSpec,
    /// Cell width `2 half_length / cells` (m); 0 for a continuous ruler.
    cell_width: Real,
    inv_cell_width: Real,
    /// `cells − 1`, the last cell's index.
    last_cell: Real,
    /// The reading is the cell centre itself: photocells, no scale, bias nor noise, and every
    /// cell centre inside `±half_length`, so that `scale · v + bias` and the final clip leave
    /// it unchanged bit for bit (a cell centre is never `−0`) and are skipped.
    ideal_cells: bool,
}

impl Default for Ruler {
    fn default() -> Self {
        Ruler::new(RulerSpec::default())
    }
}

impl Ruler {
    /// A ruler per `spec`.
    pub fn new(spec: RulerSpec) -> Self {
        let cell_width = if spec.cells > 0 { 2.0 * spec.half_length / spec.cells as Real } else { 0.0 };
        let last_cell = spec.cells.saturating_sub(1) as Real;
        let h = spec.half_length;
        // Cell centres grow with the index (every operation rounds monotonically), so the
        // first and the last bound them all.
        let centre = |cell: Real| (cell + 0.5) * cell_width - h;
        let ideal_cells = spec.cells > 0
            && cell_width > 0.0
            && spec.scale == 1.0
            && spec.bias == 0.0
            && !(spec.noise_std > 0.0)
            && centre(0.0) >= -h
            && centre(last_cell) <= h;
        Ruler {
            spec,
            cell_width,
            inv_cell_width: if cell_width > 0.0 { 1.0 / cell_width } else { 0.0 },
            last_cell,
            ideal_cells,
        }
    }

    /// The spec.
    pub fn spec(&self) -> &RulerSpec {
        &self.spec
    }

    /// Reads the ruler: exact geometry against `course`, then cells, scale, bias and noise.
    /// `hint` is the caller's piece hint for this ruler (see [`Course::ruler_crossing`]).
    #[inline]
    pub fn read(
        &self,
        course: &Course,
        position: Vec2,
        sin_cos: (Real, Real),
        hint: &mut usize,
        rng: &mut impl Rng,
    ) -> RulerReading {
        let s = &self.spec;
        let axis_left = Vec2::new(-sin_cos.0, sin_cos.1);
        match course.ruler_crossing(s.centre(position, sin_cos), axis_left, s.half_length, hint) {
            Some((exact, _)) => RulerReading { signal: self.signal_at(exact, rng), detected: true, exact },
            None => RulerReading::default(),
        }
    }

    /// [`read`](Ruler::read) with the crossing from [`Course::ruler_crossing_cached`]: the same
    /// reading, faster for a robot with a course of its own.
    #[inline]
    pub fn read_cached(
        &self,
        course: &Course,
        position: Vec2,
        sin_cos: (Real, Real),
        hint: &mut usize,
        cache: &mut RulerCache,
        rng: &mut impl Rng,
    ) -> RulerReading {
        let s = &self.spec;
        let axis_left = Vec2::new(-sin_cos.0, sin_cos.1);
        match course.ruler_crossing_cached(s.centre(position, sin_cos), axis_left, s.half_length, hint, cache) {
            Some((exact, _)) => RulerReading { signal: self.signal_at(exact, rng), detected: true, exact },
            None => RulerReading::default(),
        }
    }

    /// The signal when the line crosses the ruler at `exact` (m from its centre, to the
    /// left): cells, scale, bias and noise, as [`read`](Ruler::read) applies them.
    #[inline]
    pub(crate) fn signal_at(&self, exact: Real, rng: &mut impl Rng) -> Real {
        let s = &self.spec;
        let mut value = exact;
        if s.cells > 0 {
            // The centre of the cell the line falls in, cells counted from the right end. A
            // crossing has |exact| <= half_length, so the index is >= +0 and only its upper
            // end needs the clip (a plain comparison: neither side is NaN).
            let cell = fast_floor((value + s.half_length) * self.inv_cell_width);
            let cell = if cell < self.last_cell { cell } else { self.last_cell };
            value = (cell + 0.5) * self.cell_width - s.half_length;
            if self.ideal_cells {
                return value;
            }
        }
        value = s.scale * value + s.bias;
        if s.noise_std > 0.0 {
            let n: Real = rng.sample(StandardNormal);
            value += s.noise_std * n;
        }
        clip(value, -s.half_length, s.half_length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn read(spec: &RulerSpec, course: &Course, x: Real, y: Real, psi: Real, rng: &mut ChaCha8Rng) -> RulerReading {
        let mut hint = 0;
        Ruler::new(*spec).read(course, Vec2::new(x, y), psi.sin_cos(), &mut hint, rng)
    }

    /// On the line y = 0, a robot at (x, y0) with heading ψ reads the exact
    /// Δ = −(y0 + h sin ψ)/cos ψ of (4.6)–(4.7), which tends to the paper's −(y + hψ) (2.52).
    #[test]
    fn exact_geometry_on_a_straight_line() {
        let course = Course::straight(10.0);
        let spec = RulerSpec { cells: 0, half_length: 0.2, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for (y0, psi) in [(0.0, 0.0), (0.01, 0.0), (-0.03, 0.2), (0.02, -0.4), (0.0, 0.9)] {
            let r = read(&spec, &course, 2.0, y0, psi, &mut rng);
            let expected = -(y0 + spec.distance * psi.sin()) / psi.cos();
            assert!(r.detected, "{y0} {psi}");
            assert!((r.signal - expected).abs() < 1e-12 && (r.exact - expected).abs() < 1e-12, "{y0} {psi}: {r:?}");
        }
        // Small angles: the linear signal of §2.4.
        let r = read(&spec, &course, 2.0, 0.004, 0.002, &mut rng);
        assert!((r.signal + (0.004 + 0.15 * 0.002)).abs() < 1e-8);
    }

    /// On a circle of radius R, a robot on the line heading along it sees the line at
    /// Δ = R − √(R² − h²) to its left (the chord geometry), not 0.
    #[test]
    fn exact_geometry_on_a_circle() {
        let rr = 1.0;
        let course = Course::circle(rr);
        let spec = RulerSpec { cells: 0, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let r = read(&spec, &course, 0.0, 0.0, 0.0, &mut rng);
        let h = spec.distance;
        assert!((r.signal - (rr - (rr * rr - h * h).sqrt())).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn cells_scale_bias_and_loss() {
        let course = Course::straight(10.0);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let spec = RulerSpec { cells: 16, half_length: 0.08, ..Default::default() };
        let w = 0.01;
        for k in 0..200 {
            let y0 = -0.079 + k as Real * 0.00079;
            let r = read(&spec, &course, 1.0, y0, 0.0, &mut rng);
            let cell = ((-y0 + 0.08) / w).floor();
            assert!((r.signal - ((cell + 0.5) * w - 0.08)).abs() < 1e-12, "y0 {y0}: {r:?}");
            assert!((r.signal - r.exact).abs() <= 0.5 * w + 1e-12);
        }
        let spec = RulerSpec { cells: 0, scale: 1.1, bias: 0.002, ..Default::default() };
        let r = read(&spec, &course, 1.0, -0.03, 0.0, &mut rng);
        assert!((r.signal - (1.1 * 0.03 + 0.002)).abs() < 1e-12);
        // Saturation at the ruler's ends, and loss beyond them.
        let r = read(&spec, &course, 1.0, -0.079, 0.0, &mut rng);
        assert_eq!(r.signal, spec.half_length);
        let r = read(&spec, &course, 1.0, 0.081, 0.0, &mut rng);
        assert_eq!(r, RulerReading::default());
        // Behind the end of an open course the line is lost too.
        let r = read(&spec, &course, 9.9, 0.0, 0.0, &mut rng);
        assert!(!r.detected);
    }

    #[test]
    fn noise_has_the_configured_standard_deviation() {
        let course = Course::straight(10.0);
        let spec = RulerSpec { cells: 0, noise_std: 0.004, ..Default::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let samples: Vec<Real> =
            (0..n).map(|_| read(&spec, &course, 1.0, -0.01, 0.0, &mut rng).signal - 0.01).collect();
        let mean = samples.iter().sum::<Real>() / n as Real;
        let std = (samples.iter().map(|s| (s - mean).powi(2)).sum::<Real>() / n as Real).sqrt();
        assert!(mean.abs() < 4.0 * 0.004 / (n as Real).sqrt(), "mean {mean}");
        assert!((std - 0.004).abs() < 0.0001, "std {std}");
    }
}
