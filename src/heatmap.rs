//! Heatmap data (Fig. 5.1): a spatial predicate's truth value over a grid of player positions
//! covering the scene, relative to the reference objects of a scene (the maximum over them,
//! e.g. over all ladders). One function serves learned, hand-crafted and proxy valuations; the
//! TUI, the CLI and the notebooks all draw from it.

use candle_core::{Device, Tensor, D};

use crate::error::{check_shape, Error, Result};
use crate::grounding::AtomBlock;
use crate::layout::{FEATURES, VISIBLE, X, Y};
use crate::valuation::{Context, GroundValuation, HandCrafted, ProxyGrid, Valuation, ValuationKind};

/// Truth values of one predicate over player positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// The predicate.
    pub predicate: String,
    /// Which valuation produced it (`learned`, `handcrafted`, `proxy`, …).
    pub source: String,
    /// Grid columns (x direction).
    pub cols: usize,
    /// Grid rows (y direction, top first).
    pub rows: usize,
    /// Scene width in points.
    pub width: f64,
    /// Scene height in points.
    pub height: f64,
    /// `rows × cols` values in [0, 1], row-major, row 0 at the top of the scene.
    pub values: Vec<f32>,
    /// Centres of the visible reference objects (e.g. the ladders).
    pub references: Vec<[f32; 2]>,
}

impl Heatmap {
    /// The value at column `c`, row `r`.
    pub fn at(&self, c: usize, r: usize) -> f32 {
        self.values[r * self.cols + c]
    }

    /// The value of the cell containing scene point (x, y).
    pub fn at_point(&self, x: f64, y: f64) -> f32 {
        let c = ((x / self.width * self.cols as f64) as usize).min(self.cols - 1);
        let r = ((y / self.height * self.rows as f64) as usize).min(self.rows - 1);
        self.at(c, r)
    }
}

/// Characters for truth values from 0 to 1, for text output and terminals without colour.
pub const ASCII_RAMP: &[u8] = b" .:-=+*#%@";

/// The ASCII character of a truth value, clamped to [0, 1] (NaN as 0).
pub fn ascii_level(value: f32) -> char {
    let v = if value.is_nan() { 0.0 } else { value.clamp(0.0, 1.0) };
    ASCII_RAMP[(v * (ASCII_RAMP.len() - 1) as f32).round() as usize] as char
}

impl Heatmap {
    /// The heatmap as text, one character per cell from ' ' (0) to '@' (1), with the reference
    /// objects marked 'O' (for logs, the README and terminals without colour).
    pub fn to_ascii(&self) -> String {
        let mut cells: Vec<u8> = self.values.iter().map(|&v| ascii_level(v) as u8).collect();
        for [x, y] in &self.references {
            let c = ((f64::from(*x) / self.width * self.cols as f64) as usize).min(self.cols - 1);
            let r = ((f64::from(*y) / self.height * self.rows as f64) as usize).min(self.rows - 1);
            cells[r * self.cols + c] = b'O';
        }
        let mut out = String::with_capacity(self.rows * (self.cols + 3));
        for row in cells.chunks(self.cols) {
            out.push('|');
            out.push_str(&String::from_utf8_lossy(row));
            out.push_str("|\n");
        }
        out
    }
}

/// Evaluates `valuation` (bound to the predicate's atoms) for the player placed at the centre
/// of each of `cols × rows` cells, with the other objects as in `scene` [E, D]; each cell holds
/// the maximum over the predicate's ground atoms (its reference objects).
pub fn heatmap(
    valuation: &GroundValuation,
    ctx: &Context,
    scene: &Tensor,
    cols: usize,
    rows: usize,
) -> Result<Heatmap> {
    check_shape("heatmap scene", scene, &[Some(ctx.layout.num_rows()), Some(FEATURES)])?;
    if cols == 0 || rows == 0 {
        return Err(Error::Invalid("a heatmap needs at least one column and one row".into()));
    }
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let device = scene.device();
    let dtype = scene.dtype();
    let e = ctx.layout.num_rows();
    let p = cols * rows;
    // Player rows [P, 1, D] at the cell centres, keeping the scene player's fourth feature.
    let extra = scene.get(0)?.get(3)?.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?;
    let mut player = Vec::with_capacity(p * FEATURES);
    for r in 0..rows {
        for c in 0..cols {
            let x = (c as f64 + 0.5) * w / cols as f64;
            let y = (r as f64 + 0.5) * h / rows as f64;
            player.extend_from_slice(&[1.0, x, y, extra]);
        }
    }
    let player = Tensor::from_slice(&player, (p, 1, FEATURES), device)?.to_dtype(dtype)?;
    let rest = scene.narrow(0, 1, e - 1)?.unsqueeze(0)?.broadcast_as((p, e - 1, FEATURES))?;
    let states = Tensor::cat(&[&player, &rest.contiguous()?], 1)?; // [P, E, D]
    let v = valuation.forward(ctx, &states)?; // [P, N]
    let values = if v.dim(1)? == 0 { Tensor::zeros(p, dtype, device)? } else { v.max(D::Minus1)? };
    let values = values.to_dtype(candle_core::DType::F32)?.to_vec1::<f32>()?;
    Ok(Heatmap {
        predicate: valuation.name.clone(),
        source: kind_label(&valuation.kind).to_string(),
        cols,
        rows,
        width: w,
        height: h,
        values,
        references: references(valuation, scene)?,
    })
}

/// A valuation of `kind` for the atoms of `block` (learned ones are taken from a module, so
/// `kind` here is hand-crafted or a proxy grid), ready for [`heatmap`].
pub fn standalone_valuation(block: &AtomBlock, source: Standalone, device: &Device) -> Result<GroundValuation> {
    let (kind, valuation) = match source {
        Standalone::HandCrafted => {
            let h = HandCrafted::for_predicate(&block.name)
                .ok_or_else(|| Error::Invalid(format!("BlendRL has no hand-crafted valuation '{}'", block.name)))?;
            (ValuationKind::Handcrafted, Valuation::HandCrafted(h))
        }
        Standalone::Proxy(grid, label) => (ValuationKind::Proxy(label), Valuation::Proxy(grid)),
    };
    GroundValuation::new(block, kind, valuation, device)
}

/// Valuations that exist without a trained module.
#[derive(Debug, Clone)]
pub enum Standalone {
    /// BlendRL's hand-crafted function of the predicate.
    HandCrafted,
    /// A proxy grid, with a label (e.g. its file or source).
    Proxy(ProxyGrid, String),
}

fn kind_label(kind: &ValuationKind) -> &str {
    match kind {
        ValuationKind::Learned => "learned",
        ValuationKind::Handcrafted => "handcrafted",
        ValuationKind::Exact => "exact",
        ValuationKind::Proxy(_) => "proxy",
    }
}

fn references(valuation: &GroundValuation, scene: &Tensor) -> Result<Vec<[f32; 2]>> {
    let rows = scene.to_dtype(candle_core::DType::F32)?.to_vec2::<f32>()?;
    let mut out = Vec::new();
    for r in valuation.reference_rows() {
        let row = &rows[r];
        if row[VISIBLE] > 0.5 {
            out.push([row[X], row[Y]]);
        }
    }
    Ok(out)
}
