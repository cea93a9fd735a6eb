//! Primitive proxy functions (Section 4.2.3, kind (2)): predefined spatial functions for basic
//! concepts — left of, right of, above, below, on (overlapping) and close by — that are not
//! adapted to a particular game. The only game knowledge they use is the bounding-box size of
//! the two objects (`objects[i].size` in the config, OCAtari's w × h, Appendix A).
//!
//! # Semantics
//!
//! A binary spatial predicate p(a, b) is valued from the offset of its first argument minus its
//! second, normalised by the scene size (Eq. 4.5): the grid point (u, v) ∈ [−1, 1]² of Eq. 4.7
//! stands for the offset in points
//!
//! > Δx = x_a − x_b = u·W,  Δy = y_a − y_b = v·H
//!
//! between the objects' centres (y grows downwards, so Δy < 0 means a is higher up). With
//! a of size w_a × h_a and b of size w_b × h_b, the half extents of the pair are
//!
//! > s_x = (w_a + w_b)/2,  s_y = (h_a + h_b)/2,
//!
//! so the boxes overlap horizontally iff |Δx| < s_x and vertically iff |Δy| < s_y. Every
//! primitive is a product of logistic sigmoids σ(m/τ) of margins m in points, with a soft edge
//! width τ (`edge`, default [`DEFAULT_EDGE`] points), so that the proxy is smooth and 0.5
//! exactly on the boundary of the crisp concept:
//!
//! | primitive | value |
//! | --- | --- |
//! | `left_of`  | σ((−Δx − s_x)/τ) · O_y : a's box lies left of b's box (a's right edge left of b's left edge) |
//! | `right_of` | σ((Δx − s_x)/τ) · O_y |
//! | `above`    | σ((−Δy − s_y)/τ) · O_x : a's box lies above b's box |
//! | `below`    | σ((Δy − s_y)/τ) · O_x |
//! | `on`       | O_x · O_y : the boxes overlap |
//! | `close_by` | σ((d − g)/τ) with the gap g = ‖(max(|Δx| − s_x, 0), max(|Δy| − s_y, 0))‖₂ between the boxes |
//!
//! where O_x = σ((s_x − |Δx|)/τ) and O_y = σ((s_y − |Δy|)/τ) are the soft overlaps. For the
//! four directions the overlap factor on the other axis (the "same level" of `left_of`, the
//! "same column" of `above`) is applied when `aligned` is true (the default); with
//! `aligned: false` a direction is a half-plane, as in Seaquest where the player moves freely.
//! `close_by`'s threshold d is `distance` in points, by default the longest side of the two
//! boxes, max(w_a, h_a, w_b, h_b) ("within one object length"); overlapping boxes have g = 0.

use candle_core::Device;
use serde::{Deserialize, Serialize};

use crate::config::Scene;
use crate::error::{Error, Result};
use crate::valuation::ProxyGrid;

/// Default soft edge width τ in points: values are 0.5 on the crisp boundary, 0.88 two points
/// inside it and 0.12 two points outside (the Eq. 4.7 grid is 6.4 × 8.6 points apart at K = 49).
pub const DEFAULT_EDGE: f64 = 2.0;

/// A basic spatial concept between the first argument a and the second b of a predicate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Primitive {
    /// a's box lies left of b's box.
    LeftOf,
    /// a's box lies right of b's box.
    RightOf,
    /// a's box lies above b's box (smaller y).
    Above,
    /// a's box lies below b's box (larger y).
    Below,
    /// The boxes overlap.
    On,
    /// The gap between the boxes is below a distance.
    CloseBy,
}

impl Primitive {
    /// All primitives, in declaration order.
    pub const ALL: [Primitive; 6] =
        [Primitive::LeftOf, Primitive::RightOf, Primitive::Above, Primitive::Below, Primitive::On, Primitive::CloseBy];

    /// The config name (`left_of`, …, `close_by`).
    pub fn name(self) -> &'static str {
        match self {
            Primitive::LeftOf => "left_of",
            Primitive::RightOf => "right_of",
            Primitive::Above => "above",
            Primitive::Below => "below",
            Primitive::On => "on",
            Primitive::CloseBy => "close_by",
        }
    }

    /// Whether this is one of the four directions (which take `aligned`).
    pub fn is_direction(self) -> bool {
        matches!(self, Primitive::LeftOf | Primitive::RightOf | Primitive::Above | Primitive::Below)
    }
}

/// A primitive with its parameters, as chosen for one predicate in `aligner.proxies`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrimitiveProxy {
    /// The concept.
    pub primitive: Primitive,
    /// `close_by` only: the largest gap between the boxes, in points, that counts as close
    /// (default: the longest side of the two boxes).
    pub distance: Option<f64>,
    /// Soft edge width τ in points (default [`DEFAULT_EDGE`]).
    pub edge: Option<f64>,
    /// Directions only: whether the boxes must also overlap on the other axis (default true).
    pub aligned: Option<bool>,
}

/// σ(x) = 1 / (1 + e^(−x)).
fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl PrimitiveProxy {
    /// A primitive with default parameters.
    pub fn new(primitive: Primitive) -> PrimitiveProxy {
        PrimitiveProxy { primitive, distance: None, edge: None, aligned: None }
    }

    /// Checks the parameters: positive, finite numbers, each given only where it applies.
    /// The message names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let name = self.primitive.name();
        if let Some(d) = self.distance {
            if self.primitive != Primitive::CloseBy {
                return Err(format!("`distance` applies to close_by only, not to {name}"));
            }
            if !(d.is_finite() && d > 0.0) {
                return Err(format!("`distance` must be a positive number of points, got {d}"));
            }
        }
        if let Some(e) = self.edge {
            if !(e.is_finite() && e > 0.0) {
                return Err(format!("`edge` (the soft edge width τ) must be a positive number of points, got {e}"));
            }
        }
        if self.aligned.is_some() && !self.primitive.is_direction() {
            return Err(format!("`aligned` applies to left_of, right_of, above and below only, not to {name}"));
        }
        Ok(())
    }

    /// The soft edge width τ in points.
    pub fn edge(&self) -> f64 {
        self.edge.unwrap_or(DEFAULT_EDGE)
    }

    /// `close_by`'s threshold in points for boxes of sizes `a` and `b`.
    pub fn distance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.distance.unwrap_or_else(|| a[0].max(a[1]).max(b[0]).max(b[1]))
    }

    /// The truth value in [0, 1] for the offset (Δx, Δy) = centre of a − centre of b in points,
    /// with a of size `a` = [w_a, h_a] and b of size `b` (formulas in the module docs).
    pub fn value(&self, dx: f64, dy: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
        let tau = self.edge();
        let (sx, sy) = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0);
        let overlap_x = sigmoid((sx - dx.abs()) / tau);
        let overlap_y = sigmoid((sy - dy.abs()) / tau);
        let aligned = self.aligned.unwrap_or(true);
        let across = |o: f64| if aligned { o } else { 1.0 };
        let v = match self.primitive {
            Primitive::LeftOf => sigmoid((-dx - sx) / tau) * across(overlap_y),
            Primitive::RightOf => sigmoid((dx - sx) / tau) * across(overlap_y),
            Primitive::Above => sigmoid((-dy - sy) / tau) * across(overlap_x),
            Primitive::Below => sigmoid((dy - sy) / tau) * across(overlap_x),
            Primitive::On => overlap_x * overlap_y,
            Primitive::CloseBy => {
                let gap = (dx.abs() - sx).max(0.0).hypot((dy.abs() - sy).max(0.0));
                sigmoid((self.distance(a, b) - gap) / tau)
            }
        };
        v.clamp(0.0, 1.0)
    }

    /// The value at the normalised offset (u, v) of Eq. 4.5: Δx = u·W, Δy = v·H.
    pub fn value_normalised(&self, u: f64, v: f64, scene: &Scene, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.value(u * scene.width, v * scene.height, a, b)
    }

    /// The primitive on the K×K offset grid of Eq. 4.7, for a first argument of size `size_a`
    /// and a second of size `size_b` (both [w, h] in points) in `scene`.
    pub fn grid(&self, k: usize, scene: &Scene, size_a: [f64; 2], size_b: [f64; 2], device: &Device) -> Result<ProxyGrid> {
        self.validate().map_err(|m| Error::Invalid(format!("primitive {}: {m}", self.primitive.name())))?;
        for s in [size_a, size_b] {
            if !s.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(Error::Invalid(format!("primitive {}: object size {s:?} is not positive", self.primitive.name())));
            }
        }
        ProxyGrid::from_fn(k, device, |u, v| self.value_normalised(u, v, scene, size_a, size_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::valuation::offset_grid;

    const PLAYER: [f64; 2] = [8.0, 24.0];
    const LADDER: [f64; 2] = [8.0, 35.0];

    fn p(primitive: Primitive) -> PrimitiveProxy {
        PrimitiveProxy::new(primitive)
    }

    #[test]
    fn directions_follow_the_sign_of_first_minus_second() {
        // s_x = 8, s_y = 29.5 for player and ladder.
        let (a, b) = (PLAYER, LADDER);
        let left = p(Primitive::LeftOf);
        assert!(left.value(-40.0, 0.0, a, b) > 0.99, "player 40 points left of the ladder, same level");
        assert!(left.value(40.0, 0.0, a, b) < 0.01, "player right of the ladder");
        assert!(left.value(-40.0, 60.0, a, b) < 0.01, "one floor below: not on the same level");
        assert!(left.value(0.0, 0.0, a, b) < 0.02, "on the ladder is not left of it");
        assert!((left.value(-8.0, 0.0, a, b) - 0.5).abs() < 0.01, "0.5 where the boxes touch");
        let right = p(Primitive::RightOf);
        assert!(right.value(40.0, 5.0, a, b) > 0.99 && right.value(-40.0, 5.0, a, b) < 0.01);
        let above = p(Primitive::Above);
        // Above and below need the horizontal overlap |Δx| < s_x = 8, at most σ(8/τ) = 0.98.
        assert!(above.value(0.0, -80.0, a, b) > 0.98, "smaller y is higher up");
        assert!(above.value(0.0, 80.0, a, b) < 0.01);
        assert!(above.value(50.0, -80.0, a, b) < 0.01, "not in the same column");
        let below = p(Primitive::Below);
        assert!(below.value(1.0, 80.0, a, b) > 0.97 && below.value(1.0, -80.0, a, b) < 0.01);
    }

    #[test]
    fn unaligned_directions_are_half_planes() {
        let left = PrimitiveProxy { aligned: Some(false), ..p(Primitive::LeftOf) };
        assert!(left.value(-40.0, 100.0, PLAYER, LADDER) > 0.99);
        assert!(left.value(40.0, 100.0, PLAYER, LADDER) < 0.01);
        let below = PrimitiveProxy { aligned: Some(false), ..p(Primitive::Below) };
        assert!(below.value(-70.0, 60.0, PLAYER, LADDER) > 0.99);
    }

    #[test]
    fn on_is_box_overlap_and_close_by_is_box_gap() {
        let on = p(Primitive::On);
        assert!(on.value(0.0, 0.0, PLAYER, LADDER) > 0.97);
        assert!(on.value(3.0, 20.0, PLAYER, LADDER) > 0.9);
        assert!(on.value(16.0, 0.0, PLAYER, LADDER) < 0.02, "|Δx| = 16 > s_x = 8");
        assert!(on.value(0.0, 40.0, PLAYER, LADDER) < 0.01, "|Δy| = 40 > s_y = 29.5");
        let monkey = [6.0, 15.0];
        let close = p(Primitive::CloseBy);
        assert_eq!(close.distance(PLAYER, monkey), 24.0, "default: the longest side");
        assert!(close.value(0.0, 0.0, PLAYER, monkey) > 0.99);
        assert!(close.value(22.0, 0.0, PLAYER, monkey) > 0.98, "gap 15 < 24");
        assert!(close.value(60.0, 0.0, PLAYER, monkey) < 0.01, "gap 53");
        assert!(close.value(0.0, 100.0, PLAYER, monkey) < 0.01);
        let near = PrimitiveProxy { distance: Some(5.0), ..close };
        assert!(near.value(22.0, 0.0, PLAYER, monkey) < 0.01, "gap 15 > 5");
        assert!((near.value(12.0, 0.0, PLAYER, monkey) - 0.5).abs() < 0.01, "gap 5 = distance");
    }

    #[test]
    fn values_lie_in_the_unit_interval_with_the_expected_symmetries() {
        let scene = Scene::default();
        let (a, b) = (PLAYER, [6.0, 15.0]);
        for primitive in Primitive::ALL {
            let prim = p(primitive);
            let mirror_x = |q: Primitive| match q {
                Primitive::LeftOf => Primitive::RightOf,
                Primitive::RightOf => Primitive::LeftOf,
                q => q,
            };
            let mirror_y = |q: Primitive| match q {
                Primitive::Above => Primitive::Below,
                Primitive::Below => Primitive::Above,
                q => q,
            };
            for [u, v] in offset_grid(21) {
                let x = prim.value_normalised(u, v, &scene, a, b);
                assert!((0.0..=1.0).contains(&x), "{primitive:?} at ({u}, {v}): {x}");
                // Mirroring the offset horizontally swaps left and right; vertically, above and below.
                let mx = p(mirror_x(primitive)).value_normalised(-u, v, &scene, a, b);
                let my = p(mirror_y(primitive)).value_normalised(u, -v, &scene, a, b);
                assert!((x - mx).abs() < 1e-12 && (x - my).abs() < 1e-12, "{primitive:?} at ({u}, {v})");
            }
        }
        // `on` and `close_by` are symmetric in their arguments: swapping a and b negates the offset.
        for primitive in [Primitive::On, Primitive::CloseBy] {
            for [u, v] in offset_grid(11) {
                let x = p(primitive).value_normalised(u, v, &scene, a, b);
                let y = p(primitive).value_normalised(-u, -v, &scene, b, a);
                assert!((x - y).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn grids_follow_eq_4_7_and_parameters_are_checked() {
        let dev = Device::Cpu;
        let scene = Scene::default();
        let k = 49;
        let grid = p(Primitive::LeftOf).grid(k, &scene, PLAYER, LADDER, &dev).unwrap();
        assert_eq!(grid.values().len(), k * k);
        // Row 24 is Δy = 0; column 0 is Δx = −0.96·W (far left), column 48 far right.
        assert!(grid.values()[24 * k] > 0.99 && grid.values()[24 * k + 48] < 0.01);
        // The proxy is smooth: not all values are exactly 0 or 1.
        assert!(grid.values().iter().any(|v| *v > 0.05 && *v < 0.95));
        let bad = PrimitiveProxy { distance: Some(10.0), ..p(Primitive::On) };
        assert!(bad.validate().unwrap_err().contains("`distance` applies to close_by only"));
        assert!(bad.grid(k, &scene, PLAYER, LADDER, &dev).is_err());
        let bad = PrimitiveProxy { distance: Some(-1.0), ..p(Primitive::CloseBy) };
        assert!(bad.validate().unwrap_err().contains("positive"));
        let bad = PrimitiveProxy { edge: Some(0.0), ..p(Primitive::CloseBy) };
        assert!(bad.validate().unwrap_err().contains("`edge`"));
        let bad = PrimitiveProxy { aligned: Some(true), ..p(Primitive::On) };
        assert!(bad.validate().unwrap_err().contains("`aligned`"));
        assert!(p(Primitive::On).grid(k, &scene, [0.0, 3.0], LADDER, &dev).is_err());
    }
}
