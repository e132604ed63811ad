//! Where things end up on a figure, as computed by the same pass that draws it.

/// An axis-aligned rectangle in pixels of the figure (x to the right, y downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PxRect {
    /// Left edge.
    pub left: f64,
    /// Top edge.
    pub top: f64,
    /// Right edge.
    pub right: f64,
    /// Bottom edge.
    pub bottom: f64,
}

impl PxRect {
    /// Whether a disc of radius `radius` around `(x, y)` touches the rectangle (the disc is
    /// taken as its bounding square).
    pub fn covers(&self, x: f64, y: f64, radius: f64) -> bool {
        x >= self.left - radius
            && x <= self.right + radius
            && y >= self.top - radius
            && y <= self.bottom + radius
    }

    /// Whether the two rectangles share some area.
    pub fn intersects(&self, other: &PxRect) -> bool {
        self.left < other.right
            && other.left < self.right
            && self.top < other.bottom
            && other.top < self.bottom
    }
}

/// What a box drawn over the plotting area is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxKind {
    /// The legend.
    Legend,
    /// The note ([`crate::Panel::note`]).
    Note,
    /// The inset ([`crate::Figure::inset`]), in its host panel.
    Inset,
}

/// A box drawn over the plotting area of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedBox {
    /// What the box holds.
    pub kind: BoxKind,
    /// Where it is.
    pub rect: PxRect,
}

/// A drawn piece of data in pixels: a marker, a line vertex, a point sampled along a line or
/// error bar (at most 3 pixels apart), or a point of an arrow and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct DataPoint {
    /// Abscissa in pixels.
    pub x: f64,
    /// Ordinate in pixels (downwards).
    pub y: f64,
    /// Half the size of what is drawn there (marker radius, half the line width).
    pub radius: f64,
    /// Label of the series (`"series N"` for an unlabelled one, N counting from 0), or
    /// `"arrow LABEL"`.
    pub label: String,
}

/// The layout of one panel, or of the inset drawn inside it.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelLayout {
    /// Index of the panel in [`crate::Figure::panels`] (of the host panel for an inset).
    pub panel: usize,
    /// Whether this is the content of the inset rather than the panel itself.
    pub inset: bool,
    /// The plotting rectangle (inside the axes).
    pub plot: PxRect,
    /// Legend, note and inset boxes drawn over the plotting rectangle.
    pub boxes: Vec<PlacedBox>,
    /// The drawn data, clipped to the plotting rectangle.
    pub points: Vec<DataPoint>,
}

/// The layout of a whole figure, see [`crate::layout`].
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Panels in the order of [`crate::Figure::panels`], each followed by the inset it hosts.
    pub panels: Vec<PanelLayout>,
}

/// A box covering a drawn data point.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlap {
    /// Which box.
    pub kind: BoxKind,
    /// Index of the panel in [`crate::Figure::panels`].
    pub panel: usize,
    /// Whether the box belongs to the inset's content.
    pub inset: bool,
    /// The covered point in pixels.
    pub point: (f64, f64),
    /// Label of the series or arrow the point belongs to.
    pub label: String,
}

impl Layout {
    /// Every (box, data point) pair of a panel where the box covers the point.
    pub fn overlaps(&self) -> Vec<Overlap> {
        let mut out = Vec::new();
        for p in &self.panels {
            for b in &p.boxes {
                for d in p
                    .points
                    .iter()
                    .filter(|d| b.rect.covers(d.x, d.y, d.radius))
                {
                    out.push(Overlap {
                        kind: b.kind,
                        panel: p.panel,
                        inset: p.inset,
                        point: (d.x, d.y),
                        label: d.label.clone(),
                    });
                }
            }
        }
        out
    }
}
