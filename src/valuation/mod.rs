//! Valuation functions v^p (Sections 2.2.3, 4.2.2): the truth value of every extensional ground
//! atom, computed from the object-centric state [B, E, D] in one batched call per predicate.
//!
//! Four kinds, chosen per predicate in the game config:
//! * `learned`: an MLP f_ψ over normalised offsets, the general n-ary form of Eq. 4.5
//!   (Table 5.3: 2-64-32-1, ReLU, sigmoid);
//! * `handcrafted`: BlendRL's function for that predicate (blendrl.md §3), without its bugs;
//! * `exact`: non-spatial predicates computed from the state (visible_*, full_divers, …);
//! * `{proxy: FILE}`: a proxy's grid of values used directly, with bilinear interpolation.
//!
//! Absent objects (visible = 0) never make an atom true: every object-valued kind multiplies
//! by the visibility of all its object arguments.

mod exact;
mod handcrafted;
mod mlp;
mod proxy;

use candle_core::{DType, Device, Tensor, D};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

pub use exact::{is_exact, BoundExact, Exact, KNOWN_EXACT};
pub use handcrafted::{HandCrafted, KNOWN_HANDCRAFTED};
pub use mlp::{seeded_init, Mlp};
pub use proxy::{offset_grid, ProxyGrid};

use crate::config::{Config, Scene};
use crate::error::{check_shape, Error, Result};
use crate::grounding::{AtomBlock, GroundArg, GroundProgram};
use crate::layout::{ObjectLayout, FEATURES, VISIBLE, X, Y};
use crate::logic::Predicate;

/// How an extensional predicate is grounded, as written in the config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawKind", into = "RawKind")]
pub enum ValuationKind {
    /// A learned MLP over normalised offsets (Eq. 4.5).
    Learned,
    /// BlendRL's hand-crafted function.
    Handcrafted,
    /// Computed exactly from the state (non-spatial predicates).
    Exact,
    /// A proxy grid file (relative to the config) used directly as the valuation.
    Proxy(String),
}

/// The YAML forms of a [`ValuationKind`]: a name, or `{proxy: FILE}`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum RawKind {
    Name(String),
    Proxy {
        /// Proxy grid file.
        proxy: String,
    },
}

impl TryFrom<RawKind> for ValuationKind {
    type Error = String;

    fn try_from(raw: RawKind) -> Result<Self, String> {
        match raw {
            RawKind::Proxy { proxy } => Ok(ValuationKind::Proxy(proxy)),
            RawKind::Name(n) => match n.as_str() {
                "learned" => Ok(ValuationKind::Learned),
                "handcrafted" => Ok(ValuationKind::Handcrafted),
                "exact" => Ok(ValuationKind::Exact),
                _ => Err(format!("unknown valuation '{n}'; expected learned, handcrafted, exact or {{proxy: FILE}}")),
            },
        }
    }
}

impl From<ValuationKind> for RawKind {
    fn from(k: ValuationKind) -> RawKind {
        match k {
            ValuationKind::Learned => RawKind::Name("learned".into()),
            ValuationKind::Handcrafted => RawKind::Name("handcrafted".into()),
            ValuationKind::Exact => RawKind::Name("exact".into()),
            ValuationKind::Proxy(proxy) => RawKind::Proxy { proxy },
        }
    }
}

/// One valuation function.
#[derive(Debug, Clone)]
pub enum Valuation {
    /// Learned MLP.
    Learned(Mlp),
    /// Hand-crafted rule.
    HandCrafted(HandCrafted),
    /// Exact non-spatial predicate.
    Exact(BoundExact),
    /// Proxy grid with bilinear interpolation.
    Proxy(ProxyGrid),
}

/// One argument of a batched valuation call.
#[derive(Debug, Clone)]
pub enum ArgValue {
    /// Rows of one object per atom, [B, N, D].
    Objects(Tensor),
    /// The whole state, [B, E, D].
    State(Tensor),
}

/// What a valuation may read besides its arguments.
#[derive(Debug, Clone)]
pub struct Context {
    /// The object layout (for predicates over the whole state).
    pub layout: ObjectLayout,
    /// The scene size (for Eq. 4.5's normalisation).
    pub scene: Scene,
}

/// Column `c` of a [B, N, D] tensor as [B, N].
pub(crate) fn col(t: &Tensor, c: usize) -> Result<Tensor> {
    Ok(t.narrow(D::Minus1, c, 1)?.squeeze(D::Minus1)?)
}

/// BlendRL's `bool_to_probs`: 0.99 where `mask` holds, else 0.01.
pub(crate) fn bool_to_probs(mask: &Tensor, dtype: DType) -> Result<Tensor> {
    Ok(mask.to_dtype(dtype)?.affine(0.98, 0.01)?)
}

/// The normalised offsets of Eq. 4.5: for objects 2..n, ((x1 − xj)/W, (y1 − yj)/H), [B, N, 2(n−1)].
pub fn offsets(args: &[ArgValue], scene: &Scene) -> Result<Tensor> {
    let objs = object_args(args)?;
    let (first, rest) = objs.split_first().ok_or_else(|| Error::Invalid("spatial valuation without arguments".into()))?;
    let (x1, y1) = (col(first, X)?, col(first, Y)?);
    let mut parts = Vec::with_capacity(2 * rest.len());
    for o in rest {
        parts.push(((&x1 - col(o, X)?)? / scene.width)?);
        parts.push(((&y1 - col(o, Y)?)? / scene.height)?);
    }
    Ok(Tensor::stack(&parts, 2)?)
}

/// The product of the visibility flags of all object arguments, [B, N].
pub fn visibility(args: &[ArgValue]) -> Result<Tensor> {
    let objs = object_args(args)?;
    let mut vis = col(objs[0], VISIBLE)?;
    for o in &objs[1..] {
        vis = (vis * col(o, VISIBLE)?)?;
    }
    Ok(vis)
}

fn object_args(args: &[ArgValue]) -> Result<Vec<&Tensor>> {
    args.iter()
        .map(|a| match a {
            ArgValue::Objects(t) => Ok(t),
            ArgValue::State(_) => Err(Error::Invalid("a spatial valuation got the whole state as an argument".into())),
        })
        .collect()
}

impl Valuation {
    /// Truth values [B, N] of N atoms from their arguments.
    pub fn eval(&self, ctx: &Context, args: &[ArgValue]) -> Result<Tensor> {
        match self {
            Valuation::Learned(mlp) => {
                let x = offsets(args, &ctx.scene)?; // [B, N, 2(n−1)]
                (mlp.forward(&x)? * visibility(args)?).map_err(Error::from)
            }
            Valuation::HandCrafted(h) => h.eval(args),
            Valuation::Exact(e) => e.eval(args),
            Valuation::Proxy(grid) => {
                let x = offsets(args, &ctx.scene)?;
                (grid.interpolate(&x)? * visibility(args)?).map_err(Error::from)
            }
        }
    }

    /// The learned MLP, if this valuation is learned.
    pub fn as_learned(&self) -> Option<&Mlp> {
        match self {
            Valuation::Learned(m) => Some(m),
            _ => None,
        }
    }
}

/// Checks that a predicate can use a valuation kind (called when a config loads).
pub fn check_kind(file: &str, p: &Predicate, kind: &ValuationKind) -> Result<()> {
    let field = format!("valuations.{}", p.name);
    let objects_only = p.arg_types.iter().all(|t| t != "state");
    match kind {
        ValuationKind::Learned => {
            if p.arg_types.len() < 2 || !objects_only {
                return Err(Error::config(file, field, format!(
                    "'{}' cannot be learned: Eq. 4.5 needs two or more object arguments, it has ({})",
                    p.name, p.arg_types.join(", "))));
            }
        }
        ValuationKind::Handcrafted => {
            if HandCrafted::for_predicate(&p.name).is_none() {
                return Err(Error::config(file, field, format!(
                    "BlendRL has no hand-crafted valuation '{}'; hand-crafted valuations: {}",
                    p.name, KNOWN_HANDCRAFTED.join(", "))));
            }
            if p.arg_types.len() != 2 || !objects_only {
                return Err(Error::config(file, field, "hand-crafted spatial valuations take two object arguments"));
            }
        }
        ValuationKind::Exact => {
            Exact::for_predicate(&p.name, &p.arg_types).map_err(|m| Error::config(file, field, m))?;
        }
        ValuationKind::Proxy(_) => {
            if p.arg_types.len() != 2 || !objects_only {
                return Err(Error::config(file, field, "proxy grids cover binary spatial predicates (two object arguments)"));
            }
        }
    }
    Ok(())
}

/// Gather indices of one argument position.
#[derive(Debug, Clone)]
enum ArgIndex {
    Rows(Tensor),
    State,
}

/// A valuation bound to the ground atoms of one predicate.
#[derive(Debug, Clone)]
pub struct GroundValuation {
    /// Predicate name.
    pub name: String,
    /// The configured kind.
    pub kind: ValuationKind,
    /// The function.
    pub valuation: Valuation,
    args: Vec<ArgIndex>,
    rows: Vec<Vec<GroundArg>>,
    len: usize,
}

impl GroundValuation {
    /// Binds `valuation` to the atoms of `block`.
    pub fn new(block: &AtomBlock, kind: ValuationKind, valuation: Valuation, device: &Device) -> Result<Self> {
        let mut args = Vec::with_capacity(block.args.len());
        for column in &block.args {
            if column.iter().all(|a| matches!(a, GroundArg::State)) {
                args.push(ArgIndex::State);
            } else {
                let rows: Vec<u32> = column
                    .iter()
                    .map(|a| match a {
                        GroundArg::Row(r) => Ok(*r as u32),
                        GroundArg::State => Err(Error::Invalid(format!("mixed state/object argument in {}", block.name))),
                    })
                    .collect::<Result<_>>()?;
                args.push(ArgIndex::Rows(Tensor::from_slice(&rows, rows.len(), device)?));
            }
        }
        Ok(GroundValuation { name: block.name.clone(), kind, valuation, args, rows: block.args.clone(), len: block.len() })
    }

    /// Truth values of the predicate's atoms, [B, N].
    pub fn forward(&self, ctx: &Context, state: &Tensor) -> Result<Tensor> {
        let b = state.dim(0)?;
        if self.len == 0 {
            return Ok(Tensor::zeros((b, 0), state.dtype(), state.device())?);
        }
        let args: Vec<ArgValue> = self
            .args
            .iter()
            .map(|a| match a {
                ArgIndex::Rows(rows) => Ok(ArgValue::Objects(state.index_select(rows, 1)?)), // [B, N, D]
                ArgIndex::State => Ok(ArgValue::State(state.clone())),
            })
            .collect::<Result<_>>()?;
        let v = self.valuation.eval(ctx, &args)?;
        // Predicates over the whole state alone give one value per sample.
        Ok(if v.rank() == 1 { v.unsqueeze(1)? } else { v })
    }

    /// Rows of the objects the player is related to (all arguments after the first), e.g. the
    /// ladders a heatmap marks.
    pub fn reference_rows(&self) -> Vec<usize> {
        let mut rows: Vec<usize> = self
            .rows
            .iter()
            .skip(1)
            .flatten()
            .filter_map(|a| match a {
                GroundArg::Row(r) => Some(*r),
                GroundArg::State => None,
            })
            .collect();
        rows.sort_unstable();
        rows.dedup();
        rows
    }

    /// The atoms' arguments: `arg_rows()[j][n]` is argument j of atom n.
    pub fn arg_rows(&self) -> &[Vec<GroundArg>] {
        &self.rows
    }

    /// Number of ground atoms.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the predicate has no ground atom.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The valuations of all extensional predicates of one program, with their parameters.
pub struct ValuationSet {
    entries: Vec<GroundValuation>,
    ctx: Context,
    varmap: VarMap,
    num_atoms: usize,
}

impl ValuationSet {
    /// Builds the valuations of a grounded program as the config says; learned MLPs are created
    /// fresh (seeded by candle's RNG) in a new parameter group.
    pub fn new(config: &Config, ground: &GroundProgram, device: &Device, dtype: DType) -> Result<Self> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, dtype, device);
        let ctx = Context { layout: config.layout.clone(), scene: config.spec.scene };
        let mut entries = Vec::with_capacity(ground.extensional.len());
        for block in &ground.extensional {
            let kind = config.valuation_kind(&block.name)?;
            let valuation = build_valuation(config, block, &kind, vb.pp(&block.name), device)?;
            entries.push(GroundValuation::new(block, kind, valuation, device)?);
        }
        Ok(ValuationSet { entries, ctx, varmap, num_atoms: ground.num_extensional })
    }

    /// Values of all extensional atoms, [B, G_e], from the state [B, E, D].
    pub fn forward(&self, state: &Tensor) -> Result<Tensor> {
        check_shape("valuation input", state, &[None, Some(self.ctx.layout.num_rows()), Some(FEATURES)])?;
        let parts: Vec<Tensor> = self.entries.iter().map(|e| e.forward(&self.ctx, state)).collect::<Result<_>>()?;
        if parts.is_empty() {
            return Ok(Tensor::zeros((state.dim(0)?, 0), state.dtype(), state.device())?);
        }
        let v = Tensor::cat(&parts, 1)?;
        debug_assert_eq!(v.dim(1).ok(), Some(self.num_atoms));
        Ok(v)
    }

    /// The valuations, in atom-block order.
    pub fn entries(&self) -> &[GroundValuation] {
        &self.entries
    }

    /// The valuation of a predicate.
    pub fn get(&self, name: &str) -> Option<&GroundValuation> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// The learned predicates and their MLPs.
    pub fn learned(&self) -> impl Iterator<Item = (&str, &Mlp)> {
        self.entries.iter().filter_map(|e| e.valuation.as_learned().map(|m| (e.name.as_str(), m)))
    }

    /// Replaces the valuation of a predicate (e.g. swaps in a proxy grid used directly).
    pub fn replace(&mut self, name: &str, kind: ValuationKind, valuation: Valuation) -> Result<()> {
        let e = self.entries.iter_mut().find(|e| e.name == name).ok_or_else(|| {
            Error::Invalid(format!("the program has no extensional predicate '{name}'"))
        })?;
        e.kind = kind;
        e.valuation = valuation;
        Ok(())
    }

    /// The parameters of all learned valuations (one parameter group).
    pub fn varmap(&self) -> &VarMap {
        &self.varmap
    }

    /// What valuations may read besides their arguments.
    pub fn context(&self) -> &Context {
        &self.ctx
    }
}

/// Builds the valuation of kind `kind` for the predicate of `block`.
pub fn build_valuation(
    config: &Config,
    block: &AtomBlock,
    kind: &ValuationKind,
    vb: VarBuilder,
    device: &Device,
) -> Result<Valuation> {
    Ok(match kind {
        ValuationKind::Learned => {
            let input = 2 * (block.arg_types.len() - 1);
            Valuation::Learned(Mlp::new(input, &config.spec.valuation_mlp.hidden, vb)?)
        }
        ValuationKind::Handcrafted => Valuation::HandCrafted(
            HandCrafted::for_predicate(&block.name)
                .ok_or_else(|| Error::config(&config.file, format!("valuations.{}", block.name), "no hand-crafted valuation of this name"))?,
        ),
        ValuationKind::Exact => Valuation::Exact(
            Exact::for_predicate(&block.name, &block.arg_types)
                .map_err(|m| Error::config(&config.file, format!("valuations.{}", block.name), m))?
                .bind(&config.layout, device)?,
        ),
        ValuationKind::Proxy(path) => {
            let (file, text) = config.read_relative(&format!("valuations.{}", block.name), path)?;
            Valuation::Proxy(ProxyGrid::from_json(&file, &text, device)?)
        }
    })
}

impl ValuationSet {
    /// Re-initialises all learned valuations from `seed` (see [`seeded_init`]).
    pub fn reseed(&self, seed: u64) -> Result<()> {
        seeded_init(&self.varmap, seed)
    }
}
