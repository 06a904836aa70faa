//! Painted lines (courses).
//!
//! A [`Course`] is the line painted on the floor that the robot follows: a chain of
//! [`Piece`]s — straight segments, circular arcs and the cubic Hermite splines of Martynenko
//! (2005), eq. (4.3) — joined end to start, open or closed. It answers the questions the
//! simulator asks every step: where is the line nearest to a point ([`Course::nearest`]) and
//! where does it cross the optical ruler ([`Course::crossing`], the minimal root of (4.7)).
//!
//! # Conventions
//! - Lengths in metres, angles in radians.
//! - `s` is arc length along the line from its start (m). On a closed course it wraps modulo
//!   [`Course::length`]; on an open course it is clamped to `[0, length]`.
//! - Headings are tangent angles measured counter-clockwise from `Ox`, reported in (−π, π].
//! - Left is positive: curvature is positive when the line turns left (counter-clockwise),
//!   arc sweeps are positive counter-clockwise, and the lateral offset of a point
//!   ([`Nearest::lateral`]) is positive when the point lies to the left of the direction of
//!   travel.
//!
//! # Hot path
//! Queries never allocate. The hinted variants take a `&mut usize` piece hint that the caller
//! keeps per environment; they search only a few pieces around it, and give exactly the
//! exhaustive (`*_global`) answer whenever that answer lies within the window (see
//! [`Course::nearest`] and [`Course::crossing`] for the contracts).
//!
//! The per-step calls are [`Course::nearest`], whose [`Nearest`] already carries the heading
//! and curvature at the nearest point (no separate `heading_at` / `curvature_at` lookup), and
//! [`Course::ruler_crossing`], the crossing's `t` without its arc length. On lines and arcs
//! they cost roughly 5–20 ns each: the hinted piece is solved inline, its neighbours are ruled
//! out by precomputed half-planes, boxes and bounding circles, and the arc's polar angle uses
//! a short polynomial instead of `atan2`, except within 1e-9 rad of an arc's end, where the
//! library `atan2` decides exactly as before. A Hermite piece costs more (a quintic for the
//! nearest point, a cubic for a crossing, a Newton inversion of the arc-length table for
//! `*_at(s)`), some hundreds of nanoseconds for `nearest`.
//!
//! A batch whose envs share one course asks both queries for eight envs at once
//! (`Course::probe_group`, crate-internal): the fast path above on SIMD lanes, one env per
//! lane, giving bit for bit the scalar answer, the scalar query taking over for any lane that
//! leaves the fast path (see the `lanes` module).
//!
//! # Making courses
//! [`Course::new`] from pieces; the shipped shapes [`Course::straight`], [`Course::circle`],
//! [`Course::quarter_circles`] (the paper's (3.4)), [`Course::oval`] (each with a fallible
//! `try_` twin); turtle-style chains with [`Course::from_turtle`]; random courses with
//! [`Course::random`].

mod cache;
mod course;
pub(crate) mod lanes;
pub(crate) mod numeric;
mod piece;
mod random;
mod shapes;

pub use cache::RulerCache;
pub use course::{CORNER_TOLERANCE, Course, Crossing, HINT_WINDOW, JOINT_TOLERANCE, Nearest};
pub use piece::{HERMITE_TABLE_INTERVALS, Piece, PieceCrossing, PieceCrossings, PieceError, PieceGeom, PieceNearest};
pub use random::{RANDOM_CLEARANCE, RandomCourseScratch, RandomCourseSpec};
pub use shapes::TurtleStep;

use crate::math::Real;

/// Why a course could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CourseError {
    /// No pieces were given.
    #[error("a course needs at least one piece")]
    Empty,
    /// One of the pieces is unusable on its own.
    #[error("piece {index} is invalid: {reason}")]
    InvalidPiece {
        /// Index of the offending piece.
        index: usize,
        /// What is wrong with it.
        reason: PieceError,
    },
    /// Two consecutive pieces do not join.
    #[error(
        "piece {index} starts {gap:e} m away from where the previous piece ends \
         (at most {tol:e} m allowed, so arc length stays continuous)",
        tol = JOINT_TOLERANCE
    )]
    Gap {
        /// Index of the piece whose start is off.
        index: usize,
        /// Distance between the previous piece's end and this piece's start (m).
        gap: Real,
    },
    /// A closed course whose end does not meet its start.
    #[error(
        "the course is meant to be closed but its end is {gap:e} m away from its start \
         (at most {tol:e} m allowed)",
        tol = JOINT_TOLERANCE
    )]
    NotClosed {
        /// Distance between the last piece's end and the first piece's start (m).
        gap: Real,
    },
    /// The total length overflows to infinity.
    #[error("the total length of the pieces is not finite")]
    LengthOverflow,
    /// A shape constructor was given a parameter it cannot build from.
    #[error("parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// Its value.
        value: Real,
        /// What it must satisfy.
        reason: &'static str,
    },
}
