//! The optical ruler of §2.4: a linear array of photocells across the robot's axis.

use crate::courses::Course;
use crate::math::{Real, Vec2};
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

    /// Reads the ruler: exact geometry against `course`, then cells, scale, bias and noise.
    /// `hint` is the caller's piece hint for this ruler (see [`Course::crossing`]).
    #[inline]
    pub fn read(
        &self,
        course: &Course,
        position: Vec2,
        sin_cos: (Real, Real),
        hint: &mut usize,
        rng: &mut impl Rng,
    ) -> RulerReading {
        let axis_left = Vec2::new(-sin_cos.0, sin_cos.1);
        let Some(hit) = course.crossing(self.centre(position, sin_cos), axis_left, self.half_length, hint) else {
            return RulerReading::default();
        };
        let exact = hit.t;
        let mut value = exact;
        if self.cells > 0 {
            let w = 2.0 * self.half_length / self.cells as Real;
            let cell = ((value + self.half_length) / w).floor().clamp(0.0, (self.cells - 1) as Real);
            value = (cell + 0.5) * w - self.half_length;
        }
        value = self.scale * value + self.bias;
        if self.noise_std > 0.0 {
            let n: Real = rng.sample(StandardNormal);
            value += self.noise_std * n;
        }
        RulerReading { signal: value.clamp(-self.half_length, self.half_length), detected: true, exact }
    }
}
