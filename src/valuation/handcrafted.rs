//! BlendRL's hand-crafted valuations of the spatial predicates of both games (blendrl.md §3.2,
//! §3.3), with the bugs listed there fixed:
//! * `on_ladder` also tests the floor (via `same_level_ladder`) and the ladder's visibility;
//! * `same_level_ladder` is the effective (second) definition with half-open floor bands, so a
//!   player exactly on a band edge is on one floor, and it multiplies by the ladder's visibility;
//! * Seaquest's `close_by_*` use the Euclidean distance, not |Δx| alone.
//!
//! True atoms are 0.99 and false ones 0.01 (BlendRL's `bool_to_probs`), times visibility.

use candle_core::{DType, Tensor};

use super::{bool_to_probs, col, object_args, ArgValue};
use crate::error::Result;
use crate::layout::{VISIBLE, X, Y};

/// Names of the predicates with a hand-crafted valuation.
pub const KNOWN_HANDCRAFTED: &[&str] = &[
    "on_ladder",
    "same_level_ladder",
    "left_of_ladder",
    "right_of_ladder",
    "close_by_monkey",
    "close_by_throwncoconut",
    "close_by_fallingcoconut",
    "left_of_diver",
    "right_of_diver",
    "deeper_than_diver",
    "higher_than_diver",
    "close_by_enemy",
    "close_by_missile",
];

/// A hand-crafted spatial rule between the player (first argument) and an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandCrafted {
    /// Kangaroo: |px − ox| < 4 on the same floor.
    OnLadder,
    /// Kangaroo: py + 10 and oy in the same floor band [28,76), [76,124), [124,172).
    SameLevelLadder,
    /// Kangaroo: ox − px > 3 on the same floor.
    LeftOfLadder,
    /// Kangaroo: px − ox > 3 on the same floor.
    RightOfLadder,
    /// Euclidean distance below `radius`; with `field`, the object's x must lie in it too.
    CloseBy {
        /// Distance threshold in points.
        radius: f64,
        /// Horizontal play field [lo, hi] the object must be in (Kangaroo: 16..=144).
        field: Option<(f64, f64)>,
    },
    /// Seaquest: px < dx.
    LeftOfDiver,
    /// Seaquest: px > dx.
    RightOfDiver,
    /// Seaquest: py > dy + 4.
    DeeperThanDiver,
    /// Seaquest: py < dy − 4.
    HigherThanDiver,
}

impl HandCrafted {
    /// The hand-crafted valuation of a predicate, by name.
    pub fn for_predicate(name: &str) -> Option<HandCrafted> {
        let kangaroo_close = HandCrafted::CloseBy { radius: 32.0, field: Some((16.0, 144.0)) };
        let seaquest_close = HandCrafted::CloseBy { radius: 48.0, field: None };
        Some(match name {
            "on_ladder" => HandCrafted::OnLadder,
            "same_level_ladder" => HandCrafted::SameLevelLadder,
            "left_of_ladder" => HandCrafted::LeftOfLadder,
            "right_of_ladder" => HandCrafted::RightOfLadder,
            "close_by_monkey" | "close_by_throwncoconut" | "close_by_fallingcoconut" => kangaroo_close,
            "left_of_diver" => HandCrafted::LeftOfDiver,
            "right_of_diver" => HandCrafted::RightOfDiver,
            "deeper_than_diver" => HandCrafted::DeeperThanDiver,
            "higher_than_diver" => HandCrafted::HigherThanDiver,
            "close_by_enemy" | "close_by_missile" => seaquest_close,
            _ => return None,
        })
    }

    /// Truth values [B, N] for the player rows `args[0]` and object rows `args[1]`.
    pub fn eval(&self, args: &[ArgValue]) -> Result<Tensor> {
        let objs = object_args(args)?;
        let (p, o) = (objs[0], objs[1]);
        let dt = p.dtype();
        let (px, py) = (col(p, X)?, col(p, Y)?);
        let (ox, oy) = (col(o, X)?, col(o, Y)?);
        let vis = col(o, VISIBLE)?;
        let same_level = || -> Result<Tensor> { bool_to_probs(&same_floor(&(&py + 10.0)?, &oy)?, dt) };
        let v = match self {
            HandCrafted::OnLadder => {
                let near = (&px - &ox)?.abs()?.lt(4.0)?;
                (bool_to_probs(&near, dt)? * same_level()?)?
            }
            HandCrafted::SameLevelLadder => same_level()?,
            HandCrafted::LeftOfLadder => (bool_to_probs(&(&ox - &px)?.gt(3.0)?, dt)? * same_level()?)?,
            HandCrafted::RightOfLadder => (bool_to_probs(&(&px - &ox)?.gt(3.0)?, dt)? * same_level()?)?,
            HandCrafted::CloseBy { radius, field } => close_by(&px, &py, &ox, &oy, *radius, *field, dt)?,
            HandCrafted::LeftOfDiver => bool_to_probs(&px.lt(&ox)?, dt)?,
            HandCrafted::RightOfDiver => bool_to_probs(&px.gt(&ox)?, dt)?,
            HandCrafted::DeeperThanDiver => bool_to_probs(&py.gt(&(&oy + 4.0)?)?, dt)?,
            HandCrafted::HigherThanDiver => bool_to_probs(&py.lt(&(&oy - 4.0)?)?, dt)?,
        };
        Ok((v * vis)?)
    }
}

/// BlendRL's closeness: distance below `radius` (0.99/0.01), times "object in the play field"
/// (0.99/0.01) when a field is given. Shared with `nothing_around`.
pub(crate) fn close_by(
    px: &Tensor,
    py: &Tensor,
    ox: &Tensor,
    oy: &Tensor,
    radius: f64,
    field: Option<(f64, f64)>,
    dt: DType,
) -> Result<Tensor> {
    let dx = (px - ox)?;
    let dy = (py - oy)?;
    let dist = ((&dx * &dx)? + (&dy * &dy)?)?.sqrt()?;
    let mut v = bool_to_probs(&dist.lt(radius)?, dt)?;
    if let Some((lo, hi)) = field {
        let inside = (ox.ge(lo)?.to_dtype(dt)? * ox.le(hi)?.to_dtype(dt)?)?;
        v = (v * bool_to_probs(&inside, dt)?)?;
    }
    Ok(v)
}

/// 1 where `a` and `b` fall in the same Kangaroo floor band [28,76), [76,124), [124,172).
fn same_floor(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    let band = |y: &Tensor| -> Result<(Tensor, Tensor)> {
        let idx = ((y - 28.0)? / 48.0)?.floor()?;
        let valid = (y.ge(28.0)?.to_dtype(y.dtype())? * y.lt(172.0)?.to_dtype(y.dtype())?)?;
        Ok((idx, valid))
    };
    let (ia, va) = band(a)?;
    let (ib, vb) = band(b)?;
    Ok(((ia.eq(&ib)?.to_dtype(a.dtype())? * va)? * vb)?)
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_name_has_a_rule() {
        for name in KNOWN_HANDCRAFTED {
            assert!(HandCrafted::for_predicate(name).is_some(), "{name}");
        }
        assert!(HandCrafted::for_predicate("nothing_around").is_none());
    }
}
