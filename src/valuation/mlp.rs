//! The learned valuation f_ψ of Eq. 4.5–4.6: an MLP over normalised offsets (Table 5.3:
//! 2-64-32-1 with ReLU and a sigmoid output).

use candle_core::{Module, Tensor};
use candle_nn::{linear, Linear, VarBuilder};

use crate::error::Result;

/// A multilayer perceptron ending in a sigmoid, applied to the last dimension.
#[derive(Debug, Clone)]
pub struct Mlp {
    layers: Vec<Linear>,
    input: usize,
}

impl Mlp {
    /// Builds `input → hidden… → 1` with parameters `fc0`, `fc1`, …, `out` under `vb`.
    pub fn new(input: usize, hidden: &[usize], vb: VarBuilder) -> Result<Mlp> {
        let mut layers = Vec::with_capacity(hidden.len() + 1);
        let mut width = input;
        for (i, &h) in hidden.iter().enumerate() {
            layers.push(linear(width, h, vb.pp(format!("fc{i}")))?);
            width = h;
        }
        layers.push(linear(width, 1, vb.pp("out"))?);
        Ok(Mlp { layers, input })
    }

    /// Number of input features (2 per related object).
    pub fn input(&self) -> usize {
        self.input
    }

    /// Truth values in (0, 1): [..., input] → [...].
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let lead: Vec<usize> = dims[..dims.len() - 1].to_vec();
        let n: usize = lead.iter().product();
        let mut h = x.reshape((n, self.input))?;
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            h = layer.forward(&h)?;
            if i < last {
                h = h.relu()?;
            }
        }
        Ok(candle_nn::ops::sigmoid(&h)?.reshape(lead)?)
    }
}

/// Re-initialises every `*.weight` [out, in] and `*.bias` [out] of a parameter group from a
/// seeded generator, with PyTorch's default `Linear` bounds U(−1/√in, 1/√in), so that runs are
/// reproducible from their seed (candle's own initialisation is not seedable on the CPU).
pub fn seeded_init(varmap: &candle_nn::VarMap, seed: u64) -> Result<()> {
    let data = varmap
        .data()
        .lock()
        .map_err(|_| crate::error::Error::Invalid("parameter map poisoned".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let fan_in = |name: &str| -> usize {
        let base = name.trim_end_matches(".bias").trim_end_matches(".weight");
        data.get(&format!("{base}.weight")).and_then(|w| w.dims().get(1).copied()).unwrap_or(1)
    };
    let mut rng = crate::rng::SplitMix64::new(seed);
    for name in names {
        let var = &data[name];
        let bound = 1.0 / (fan_in(name) as f64).sqrt();
        let n = var.elem_count();
        let values: Vec<f64> = (0..n).map(|_| (rng.next_f64() * 2.0 - 1.0) * bound).collect();
        let t = Tensor::from_vec(values, var.dims(), var.device())?.to_dtype(var.dtype())?;
        var.set(&t)?;
    }
    Ok(())
}
