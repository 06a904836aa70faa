//! The shipped course shapes and the turtle-style builder.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::math::{Real, Vec2};

use super::{Course, CourseError, Piece};

/// One step of [`Course::from_turtle`], continuing from the current point and heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TurtleStep {
    /// Go straight.
    Line {
        /// Length (m), positive.
        length: Real,
    },
    /// Turn along a circular arc tangent to the current heading.
    Arc {
        /// Radius (m), positive.
        radius: Real,
        /// Signed turning angle (rad): positive = left (counter-clockwise), `0 < |angle| <= 2π`.
        angle: Real,
    },
    /// A Hermite cubic (Martynenko (4.3)) from the current point to `to`:
    /// `P0` = current point, `Q0 = q0 ·` current unit tangent, `P1 = to`,
    /// `Q1 = q1 · (cos heading, sin heading)`.
    Hermite {
        /// End point `P1` (m).
        to: Vec2,
        /// Heading at the end (rad CCW from `Ox`).
        heading: Real,
        /// Magnitude of the start tangent `|Q0|` (m per unit spline parameter), positive.
        q0: Real,
        /// Magnitude of the end tangent `|Q1|` (m per unit spline parameter), positive.
        q1: Real,
    },
}

/// The shipped shapes' infallible constructors: their only failure is a caller error.
fn or_panic(r: Result<Course, CourseError>) -> Course {
    match r {
        Ok(c) => c,
        Err(e) => panic!("invalid course parameters: {e}"),
    }
}

fn positive(name: &'static str, value: Real) -> Result<Real, CourseError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(CourseError::InvalidParameter { name, value, reason: "must be positive and finite" })
    }
}

impl Course {
    /// A straight line of `length` m from the origin along `+x`. Open; length `length`.
    ///
    /// # Panics
    /// If `length` is not positive and finite; [`try_straight`](Course::try_straight) is the
    /// fallible version.
    pub fn straight(length: Real) -> Course {
        or_panic(Course::try_straight(length))
    }

    /// [`straight`](Course::straight), returning an error for a bad parameter.
    pub fn try_straight(length: Real) -> Result<Course, CourseError> {
        let length = positive("length", length)?;
        Course::new(vec![Piece::Line { start: Vec2::ZERO, end: Vec2::new(length, 0.0) }], false)
    }

    /// A circle of `radius` m, closed, starting at the origin heading `+x` and turning left
    /// around the centre `(0, radius)`. Built from four quarter arcs; length `2π·radius`,
    /// curvature `+1/radius` everywhere.
    ///
    /// # Panics
    /// If `radius` is not positive and finite, or so large (≳ 1e9 m) that rounding opens the
    /// joints by more than [`JOINT_TOLERANCE`](super::JOINT_TOLERANCE);
    /// [`try_circle`](Course::try_circle) is the fallible version.
    pub fn circle(radius: Real) -> Course {
        or_panic(Course::try_circle(radius))
    }

    /// [`circle`](Course::circle), returning an error for a bad parameter.
    pub fn try_circle(radius: Real) -> Result<Course, CourseError> {
        let radius = positive("radius", radius)?;
        let center = Vec2::new(0.0, radius);
        let pieces = (0..4)
            .map(|k| Piece::Arc { center, radius, start_angle: -FRAC_PI_2 + k as Real * FRAC_PI_2, sweep: FRAC_PI_2 })
            .collect();
        Course::new(pieces, true)
    }

    /// Martynenko's test path (3.4), open, of two quarter circles of radius `radius` (m):
    /// first `X = R sin θ`, `Y = R(1 − cos θ)` — centre `(0, R)`, a left turn from the origin
    /// heading `+x` to `(R, R)` heading `+y` — then `X = R(2 − cos θ)`, `Y = R(1 + sin θ)` —
    /// centre `(2R, R)`, a right turn to `(2R, 2R)` heading `+x`; `θ ∈ [0, π/2]`.
    /// Length `π·R`; curvature `+1/R` then `−1/R`; G1 at the inflection.
    ///
    /// # Panics
    /// As [`circle`](Course::circle); [`try_quarter_circles`](Course::try_quarter_circles) is
    /// the fallible version.
    pub fn quarter_circles(radius: Real) -> Course {
        or_panic(Course::try_quarter_circles(radius))
    }

    /// [`quarter_circles`](Course::quarter_circles), returning an error for a bad parameter.
    pub fn try_quarter_circles(radius: Real) -> Result<Course, CourseError> {
        let r = positive("radius", radius)?;
        Course::new(
            vec![
                Piece::Arc { center: Vec2::new(0.0, r), radius: r, start_angle: -FRAC_PI_2, sweep: FRAC_PI_2 },
                Piece::Arc { center: Vec2::new(2.0 * r, r), radius: r, start_angle: PI, sweep: -FRAC_PI_2 },
            ],
            false,
        )
    }

    /// A closed stadium: a straight of `straight_length` m along `+x` from the origin, a left
    /// semicircle of `radius` m (centre `(L, R)`) up to `(L, 2R)`, a straight back to
    /// `(0, 2R)`, and a left semicircle (centre `(0, R)`) down to the origin.
    /// Length `2L + 2πR`; G1 everywhere, curvature jumping between `0` and `1/R`.
    ///
    /// # Panics
    /// If either parameter is not positive and finite, or they are absurdly large (≳ 1e9 m);
    /// [`try_oval`](Course::try_oval) is the fallible version.
    pub fn oval(straight_length: Real, radius: Real) -> Course {
        or_panic(Course::try_oval(straight_length, radius))
    }

    /// [`oval`](Course::oval), returning an error for a bad parameter.
    pub fn try_oval(straight_length: Real, radius: Real) -> Result<Course, CourseError> {
        let l = positive("straight_length", straight_length)?;
        let r = positive("radius", radius)?;
        Course::new(
            vec![
                Piece::Line { start: Vec2::ZERO, end: Vec2::new(l, 0.0) },
                Piece::Arc { center: Vec2::new(l, r), radius: r, start_angle: -FRAC_PI_2, sweep: PI },
                Piece::Line { start: Vec2::new(l, 2.0 * r), end: Vec2::new(0.0, 2.0 * r) },
                Piece::Arc { center: Vec2::new(0.0, r), radius: r, start_angle: FRAC_PI_2, sweep: PI },
            ],
            true,
        )
    }

    /// A chain built like turtle graphics from the pose (`start` m, `heading` rad): each step
    /// continues from where, and in the direction in which, the previous one ended, so every
    /// internal joint is G1-continuous (position and heading). With `closed = true` the end must
    /// meet `start` within [`JOINT_TOLERANCE`](super::JOINT_TOLERANCE) (else
    /// [`CourseError::NotClosed`]); a heading mismatch at the closure is allowed and shows up in
    /// [`Course::corners`].
    pub fn from_turtle(start: Vec2, heading: Real, steps: &[TurtleStep], closed: bool) -> Result<Course, CourseError> {
        if !(start.x.is_finite() && start.y.is_finite()) {
            return Err(CourseError::InvalidParameter {
                name: "start",
                value: if start.x.is_finite() { start.y } else { start.x },
                reason: "must be finite",
            });
        }
        if !heading.is_finite() {
            return Err(CourseError::InvalidParameter { name: "heading", value: heading, reason: "must be finite" });
        }
        let mut p = start;
        let mut th = heading;
        let mut pieces = Vec::with_capacity(steps.len());
        for step in steps {
            match *step {
                TurtleStep::Line { length } => {
                    let length = positive("length", length)?;
                    let end = p + Vec2::from_angle(th) * length;
                    pieces.push(Piece::Line { start: p, end });
                    p = end;
                }
                TurtleStep::Arc { radius, angle } => {
                    let radius = positive("radius", radius)?;
                    if !(angle.is_finite() && angle != 0.0) {
                        return Err(CourseError::InvalidParameter {
                            name: "angle",
                            value: angle,
                            reason: "must be finite and non-zero",
                        });
                    }
                    // The centre is on the side we turn to; the start's polar angle seen from
                    // it is the heading minus a quarter turn in the turning direction.
                    let sign = angle.signum();
                    let center = p + Vec2::from_angle(th).perp() * (radius * sign);
                    let start_angle = th - sign * FRAC_PI_2;
                    let piece = Piece::Arc { center, radius, start_angle, sweep: angle };
                    // Continue from the arc's own end point, so the joint gap is pure rounding.
                    p = piece.end();
                    pieces.push(piece);
                    th += angle;
                }
                TurtleStep::Hermite { to, heading, q0, q1 } => {
                    let q0 = positive("q0", q0)?;
                    let q1 = positive("q1", q1)?;
                    pieces.push(Piece::Hermite {
                        p0: p,
                        p1: to,
                        q0: Vec2::from_angle(th) * q0,
                        q1: Vec2::from_angle(heading) * q1,
                    });
                    p = to;
                    th = heading;
                }
            }
        }
        Course::new(pieces, closed)
    }
}

