//! The concept aligner (Section 4.2.3): the K×K offset grid of Eq. 4.7, the mean binary cross
//! entropy of Eq. 4.8 between each learned valuation f_ψ^p and its proxy g^p on that grid, and
//! the annealed coefficient (1 − γ_CA·t/T)·c_CA of Eq. 4.9.
//!
//! Proxy values are computed once, when a proxy is set, and cached as a [K²] tensor. Eq. 4.8
//! averages over the learned predicates that have a proxy; a learned predicate without one is
//! not aligned.

use std::collections::BTreeMap;

use candle_core::{DType, Device, Tensor};

use crate::config::{AlignerSpec, Config};
use crate::error::{Error, Result};
use crate::proxy::configured_proxy;
use crate::valuation::{ProxyGrid, ValuationSet};

pub use crate::valuation::offset_grid;

/// BCE clamps truth values to [ε, 1 − ε] before the logarithm.
const EPS: f64 = 1e-7;

/// The concept aligner of one program's learned valuations.
#[derive(Debug, Clone)]
pub struct ConceptAligner {
    k: usize,
    grid: Tensor,
    targets: BTreeMap<String, Tensor>,
    /// c_CA.
    pub c_ca: f64,
    /// γ_CA.
    pub gamma_ca: f64,
}

impl ConceptAligner {
    /// An aligner on the K×K grid with no proxies yet.
    pub fn new(spec: &AlignerSpec, device: &Device, dtype: DType) -> Result<ConceptAligner> {
        let k = spec.grid;
        let pts: Vec<f64> = offset_grid(k).into_iter().flatten().collect();
        let grid = Tensor::from_slice(&pts, (k * k, 2), device)?.to_dtype(dtype)?; // [K², 2]
        Ok(ConceptAligner { k, grid, targets: BTreeMap::new(), c_ca: spec.c_ca, gamma_ca: spec.gamma_ca })
    }

    /// An aligner with the proxies of the config's `aligner.proxies`: from a folder, one
    /// `<predicate>.json` per learned predicate of `valuations`; from a map, the source given
    /// for each learned predicate (a primitive, Section 4.2.3 (2), or a grid file), leaving
    /// learned predicates without an entry unaligned.
    pub fn from_config(config: &Config, valuations: &ValuationSet, device: &Device, dtype: DType) -> Result<ConceptAligner> {
        let spec = &config.spec.aligner;
        let mut aligner = Self::new(spec, device, dtype)?;
        for (name, _) in valuations.learned() {
            if let Some(grid) = configured_proxy(config, name, aligner.k, device)? {
                aligner.set_proxy(name, &grid)?;
            }
        }
        Ok(aligner)
    }

    /// K.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The grid offsets, [K², 2].
    pub fn grid(&self) -> &Tensor {
        &self.grid
    }

    /// Sets (or replaces) the proxy of a predicate; its values on the grid are cached.
    pub fn set_proxy(&mut self, predicate: &str, proxy: &ProxyGrid) -> Result<()> {
        let target = proxy.interpolate(&self.grid)?.to_dtype(self.grid.dtype())?; // [K²]
        self.targets.insert(predicate.to_string(), target);
        Ok(())
    }

    /// Removes a predicate's proxy.
    pub fn remove_proxy(&mut self, predicate: &str) {
        self.targets.remove(predicate);
    }

    /// The predicates that have a proxy.
    pub fn predicates(&self) -> impl Iterator<Item = &str> {
        self.targets.keys().map(String::as_str)
    }

    /// The cached proxy values of a predicate on the grid, [K²].
    pub fn target(&self, predicate: &str) -> Option<&Tensor> {
        self.targets.get(predicate)
    }

    /// L_CA of Eq. 4.8 (a scalar), or `None` when no learned predicate has a proxy.
    pub fn loss(&self, valuations: &ValuationSet) -> Result<Option<Tensor>> {
        let mut terms = Vec::new();
        for (name, mlp) in valuations.learned() {
            let Some(target) = self.targets.get(name) else { continue };
            if mlp.input() != 2 {
                return Err(Error::Invalid(format!(
                    "the aligner's grid is two-dimensional (Eq. 4.7), but '{name}' relates {} objects",
                    mlp.input() / 2 + 1
                )));
            }
            let v = mlp.forward(&self.grid.to_dtype(target.dtype())?)?; // [K²]
            terms.push(bce(&v, target)?);
        }
        if terms.is_empty() {
            return Ok(None);
        }
        let n = terms.len() as f64;
        Ok(Some((Tensor::stack(&terms, 0)?.sum_all()? / n)?))
    }

    /// Fits the learned valuations to their proxies alone, minimising L_CA with Adam for
    /// `steps` steps (no RL; the "re-align" of a warm start). Returns L_CA after the fit.
    pub fn fit(&self, valuations: &ValuationSet, steps: usize, lr: f64) -> Result<Option<f64>> {
        let vars = crate::logic_policy::sorted_vars(valuations.varmap());
        let mut adam = crate::ppo::Adam::new(vec![("valuations".into(), vars)], lr, 1e-8)?;
        for _ in 0..steps {
            let Some(loss) = self.loss(valuations)? else { return Ok(None) };
            adam.step(&loss.backward()?)?;
        }
        self.loss(valuations)?.map(|l| Ok(f64::from(l.to_dtype(DType::F32)?.to_scalar::<f32>()?))).transpose()
    }

    /// The mean entropy of the proxies (the lower bound of L_CA, reached when f_ψ = g).
    pub fn proxy_entropy(&self, valuations: &ValuationSet) -> Result<f64> {
        let mut total = 0.0;
        let mut n = 0usize;
        for (name, _) in valuations.learned() {
            if let Some(t) = self.targets.get(name) {
                total += bce(t, t)?.to_dtype(DType::F64)?.to_scalar::<f64>()?;
                n += 1;
            }
        }
        Ok(if n == 0 { 0.0 } else { total / n as f64 })
    }

    /// The coefficient (1 − γ_CA·t/T)·c_CA of Eq. 4.9 at step t of T.
    pub fn coefficient(&self, t: u64, total: u64) -> f64 {
        let frac = if total == 0 { 0.0 } else { (t as f64 / total as f64).min(1.0) };
        (1.0 - self.gamma_ca * frac) * self.c_ca
    }
}

/// Mean binary cross entropy −[p̂ log v + (1 − p̂) log(1 − v)] over a vector.
fn bce(v: &Tensor, target: &Tensor) -> Result<Tensor> {
    let v = v.clamp(EPS, 1.0 - EPS)?;
    let pos = (target * v.log()?)?;
    let neg = (target.affine(-1.0, 1.0)? * v.affine(-1.0, 1.0)?.log()?)?;
    Ok((pos + neg)?.mean_all()?.neg()?)
}
