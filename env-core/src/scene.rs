//! What to draw of one env: a small scene of primitives in world units, which every task
//! describes ([`Task::scene`](crate::tasks::Task::scene)) and one renderer draws (the Python
//! package's `wheelgym.render`). A scene is plain data: it travels unchanged from the batch
//! through the env server (as JSON) to the renderer.
//!
//! A scene is one or more [`Panel`]s drawn side by side, each a square view of the plane
//! (x to the right, y up) with its own shapes, drawn in order. Lengths are in metres; stroke
//! widths are in metres with a minimum in pixels, so that thin lines stay visible in a small
//! image; marker and text sizes are in pixels.
//!
//! ```
//! use env_core::scene::{Panel, Scene, Shape, Stroke};
//! let mut panel = Panel::new([0.0, 0.0], 4.0);
//! panel.shapes.push(Shape::Polyline {
//!     points: vec![[-1.0, 0.0], [1.0, 0.0]],
//!     closed: false,
//!     stroke: Stroke::new([40, 40, 40], 0.02, 2.0),
//! });
//! panel.shapes.push(Shape::Marker { at: [0.0, 0.0], radius_px: 4.0, color: [220, 30, 30] });
//! let scene = Scene { panels: vec![panel] };
//! let json = serde_json::to_string(&scene).unwrap();
//! assert_eq!(serde_json::from_str::<Scene>(&json).unwrap(), scene);
//! ```

use serde::{Deserialize, Serialize};

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// A point of the plane (m).
pub type Point = [f64; 2];

/// What to draw of one env: panels side by side, each `size × size` pixels in the image.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The panels, left to right (at least one).
    pub panels: Vec<Panel>,
}

/// A square view of the plane and what is drawn in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    /// The point at the centre of the view (m).
    pub centre: Point,
    /// The width (and height) of the view (m).
    pub width: f64,
    /// The background colour.
    pub background: Rgb,
    /// The shapes, drawn in order (later ones on top).
    pub shapes: Vec<Shape>,
}

impl Panel {
    /// An empty panel of the light default background centred at `centre`, `width` metres
    /// across.
    pub fn new(centre: Point, width: f64) -> Self {
        Panel { centre, width, background: [246, 246, 240], shapes: Vec::new() }
    }

    /// An empty panel framing the box `lo..hi` (m) as LineFollow frames its course: the larger
    /// side plus 10% and `margin` metres.
    pub fn framing(lo: Point, hi: Point, margin: f64) -> Self {
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        Panel::new(centre, span * 1.1 + margin)
    }
}

/// How a line is stroked: a colour and a width in metres, at least `min_px` pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    /// The colour.
    pub color: Rgb,
    /// The width (m).
    pub width: f64,
    /// The least width in pixels.
    pub min_px: f64,
}

impl Stroke {
    /// A stroke of `width` metres, at least `min_px` pixels.
    pub const fn new(color: Rgb, width: f64, min_px: f64) -> Self {
        Stroke { color, width, min_px }
    }
}

/// One drawing primitive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Shape {
    /// A polyline through `points`, closed back to the first when `closed`.
    Polyline {
        /// The vertices (m).
        points: Vec<Point>,
        /// Whether the last vertex joins the first.
        closed: bool,
        /// The stroke.
        stroke: Stroke,
    },
    /// A filled and/or outlined polygon.
    Polygon {
        /// The vertices (m).
        points: Vec<Point>,
        /// The fill colour, if filled.
        fill: Option<Rgb>,
        /// The outline, if outlined.
        stroke: Option<Stroke>,
    },
    /// A circle of `radius` metres.
    Circle {
        /// The centre (m).
        centre: Point,
        /// The radius (m).
        radius: f64,
        /// The fill colour, if filled.
        fill: Option<Rgb>,
        /// The outline, if outlined.
        stroke: Option<Stroke>,
    },
    /// A dot of a fixed size on screen (a sensor hit, a target, a point of interest).
    Marker {
        /// Where (m).
        at: Point,
        /// Its radius in pixels.
        radius_px: f64,
        /// The colour.
        color: Rgb,
    },
    /// A line of text, its top-left corner at `at`.
    Text {
        /// Where its top-left corner is (m).
        at: Point,
        /// The text.
        text: String,
        /// Its height in pixels.
        size_px: f64,
        /// The colour.
        color: Rgb,
    },
    /// Shapes given in the frame of a body at `pose` = `[x, y, heading]` (m, m, rad): an
    /// oriented robot outline, its wheels and sensors, drawn where the robot is.
    Body {
        /// The body's position and heading (counter-clockwise from +x).
        pose: [f64; 3],
        /// The shapes, in body coordinates (x forward, y to the left).
        shapes: Vec<Shape>,
    },
}

impl Shape {
    /// A polyline segment from `a` to `b`.
    pub fn segment(a: Point, b: Point, stroke: Stroke) -> Shape {
        Shape::Polyline { points: vec![a, b], closed: false, stroke }
    }
}
