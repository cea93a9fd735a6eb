//! Exact valuations of non-spatial predicates (Section 4.2.2: "such information can be obtained
//! exactly"), read from the object rows the layout assigns, never from hard-coded slices
//! (blendrl.md §9.3–9.4). Values are exactly 0 or 1.

use candle_core::{Device, Tensor, D};

use super::handcrafted::close_by;
use super::{col, ArgValue};
use crate::error::{Error, Result};
use crate::layout::{ObjectLayout, EXTRA, VISIBLE, X, Y};

/// Names of the exact predicates (besides the family `visible_<type>`).
pub const KNOWN_EXACT: &[&str] = &["nothing_around", "full_divers", "not_full_divers", "oxygen_low"];

/// Oxygen below which `oxygen_low` holds (BlendRL's threshold on the 0–64 bar).
pub const OXYGEN_LOW: f64 = 24.0;

/// Whether an exact valuation exists for a predicate name.
pub fn is_exact(name: &str) -> bool {
    KNOWN_EXACT.contains(&name) || name.starts_with("visible_")
}

/// An exact non-spatial predicate.
#[derive(Debug, Clone, PartialEq)]
pub enum Exact {
    /// `visible_T(X)`: the object is present.
    Visible,
    /// `nothing_around(Z)`: no monkey, falling or thrown coconut is close to the player
    /// (BlendRL's `close`: distance < 32 and inside the play field), 1 − max over them.
    NothingAround,
    /// `full_divers(Z)`: all collected-diver slots are occupied.
    FullDivers,
    /// `not_full_divers(Z)`: fewer divers collected than slots.
    NotFullDivers,
    /// `oxygen_low(B)`: the oxygen bar's value is below [`OXYGEN_LOW`].
    OxygenLow,
}

impl Exact {
    /// The exact valuation of a predicate, checking its argument types.
    pub fn for_predicate(name: &str, arg_types: &[String]) -> Result<Exact, String> {
        let args: Vec<&str> = arg_types.iter().map(String::as_str).collect();
        let want = |expected: &[&str], e: Exact| -> Result<Exact, String> {
            if args == expected {
                Ok(e)
            } else {
                Err(format!("the exact valuation '{name}' takes ({}), the program declares ({})", expected.join(", "), args.join(", ")))
            }
        };
        match name {
            "nothing_around" => want(&["state"], Exact::NothingAround),
            "full_divers" => want(&["state"], Exact::FullDivers),
            "not_full_divers" => want(&["state"], Exact::NotFullDivers),
            "oxygen_low" => want(&["oxygen_bar"], Exact::OxygenLow),
            _ if name.starts_with("visible_") => {
                if args.len() == 1 && args[0] != "state" {
                    Ok(Exact::Visible)
                } else {
                    Err(format!("'{name}' takes one object argument"))
                }
            }
            _ => Err(format!(
                "no exact valuation '{name}'; exact valuations: visible_<type>, {}",
                KNOWN_EXACT.join(", ")
            )),
        }
    }

    /// Binds the valuation to a layout: the rows it reads from the whole state are looked up
    /// once here, so a layout without them is an error when the config loads, not mid-training.
    pub fn bind(self, layout: &ObjectLayout, device: &Device) -> Result<BoundExact> {
        let rows = match self {
            Exact::NothingAround => Some(rows_of(layout, &["monkey", "falling_coconut", "thrown_coconut"], device)?),
            Exact::FullDivers | Exact::NotFullDivers => Some(rows_of(layout, &["collected_diver"], device)?),
            Exact::Visible | Exact::OxygenLow => None,
        };
        Ok(BoundExact { kind: self, rows, player_row: layout.player_row() })
    }
}

/// An exact valuation with the state rows it reads.
#[derive(Debug, Clone)]
pub struct BoundExact {
    kind: Exact,
    rows: Option<Tensor>,
    player_row: usize,
}

impl BoundExact {
    /// Which predicate this is.
    pub fn kind(&self) -> &Exact {
        &self.kind
    }

    /// Truth values, [B, N] for object arguments or [B] for the whole state.
    pub fn eval(&self, args: &[ArgValue]) -> Result<Tensor> {
        match (&self.kind, args, &self.rows) {
            (Exact::Visible, [ArgValue::Objects(o)], _) => col(o, VISIBLE),
            (Exact::OxygenLow, [ArgValue::Objects(o)], _) => {
                let low = col(o, EXTRA)?.lt(OXYGEN_LOW)?.to_dtype(o.dtype())?;
                Ok((low * col(o, VISIBLE)?)?)
            }
            (Exact::NothingAround, [ArgValue::State(z)], Some(rows)) => {
                let targets = z.index_select(rows, 1)?; // [B, T, D]
                let (b, t) = (targets.dim(0)?, targets.dim(1)?);
                let player = z.narrow(1, self.player_row, 1)?; // [B, 1, D]
                let px = col(&player, X)?.broadcast_as((b, t))?;
                let py = col(&player, Y)?.broadcast_as((b, t))?;
                let close = close_by(&px, &py, &col(&targets, X)?, &col(&targets, Y)?, 32.0, Some((16.0, 144.0)), z.dtype())?;
                let close = (close * col(&targets, VISIBLE)?)?; // [B, T]
                Ok(close.max(D::Minus1)?.affine(-1.0, 1.0)?)
            }
            (Exact::FullDivers | Exact::NotFullDivers, [ArgValue::State(z)], Some(rows)) => {
                let n = rows.dim(0)? as f64;
                let count = col(&z.index_select(rows, 1)?, VISIBLE)?.sum(D::Minus1)?; // [B]
                let full = count.ge(n - 0.5)?.to_dtype(z.dtype())?;
                Ok(if self.kind == Exact::FullDivers { full } else { full.affine(-1.0, 1.0)? })
            }
            _ => Err(Error::Invalid(format!("exact valuation {:?} called with the wrong arguments", self.kind))),
        }
    }
}

fn rows_of(layout: &ObjectLayout, types: &[&str], device: &Device) -> Result<Tensor> {
    let rows: Vec<u32> = types
        .iter()
        .filter_map(|t| layout.category(t))
        .flat_map(|c| c.rows().map(|r| r as u32))
        .collect();
    if rows.is_empty() {
        return Err(Error::Invalid(format!("the object layout has none of the categories {}", types.join(", "))));
    }
    Ok(Tensor::from_slice(&rows, rows.len(), device)?)
}
