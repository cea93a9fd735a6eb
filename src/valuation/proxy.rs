//! A proxy function g^p evaluated on the K×K offset grid of Eq. 4.7, used either as the
//! concept aligner's target (Eq. 4.8) or directly as a valuation with bilinear interpolation
//! (the "ChatGPT"/"Claude" rows of Table 5.4). Proxy sources (LLM code) produce these grids.

use candle_core::{DType, Device, Tensor, D};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Values of a proxy on the K×K grid: `values[i]` belongs to offset
/// (Δx_i, Δy_i) = 2/(K+1)·((i mod K) + 1, ⌊i/K⌋ + 1) − 1 (Eq. 4.7).
#[derive(Debug, Clone)]
pub struct ProxyGrid {
    k: usize,
    values: Vec<f32>,
    tensor: Tensor,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProxyFile {
    /// Grid size K.
    k: usize,
    /// K·K values in [0, 1], in the order of Eq. 4.7.
    values: Vec<f64>,
    /// Optional: predicate the proxy is for.
    #[serde(default)]
    predicate: Option<String>,
    /// Optional: where the proxy came from (LLM, primitive, file).
    #[serde(default)]
    source: Option<String>,
}

/// The offsets of the K×K grid of Eq. 4.7, as K² pairs (Δx, Δy).
pub fn offset_grid(k: usize) -> Vec<[f64; 2]> {
    let step = 2.0 / (k as f64 + 1.0);
    (0..k * k).map(|i| [step * ((i % k) as f64 + 1.0) - 1.0, step * ((i / k) as f64 + 1.0) - 1.0]).collect()
}

impl ProxyGrid {
    /// A grid from K² values in [0, 1].
    pub fn new(k: usize, values: Vec<f32>, device: &Device) -> Result<ProxyGrid> {
        if k < 2 {
            return Err(Error::Invalid(format!("a proxy grid needs K ≥ 2, got {k}")));
        }
        if values.len() != k * k {
            return Err(Error::Invalid(format!("a {k}×{k} proxy grid needs {} values, got {}", k * k, values.len())));
        }
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !(0.0..=1.0).contains(*v)) {
            return Err(Error::Invalid(format!("proxy value {i} is {v}, outside [0, 1]")));
        }
        let tensor = Tensor::from_slice(&values, k * k, device)?;
        Ok(ProxyGrid { k, values, tensor })
    }

    /// Evaluates a function of the offset (Δx, Δy) on the grid of Eq. 4.7.
    pub fn from_fn(k: usize, device: &Device, f: impl Fn(f64, f64) -> f64) -> Result<ProxyGrid> {
        let values = offset_grid(k).iter().map(|[x, y]| f(*x, *y).clamp(0.0, 1.0) as f32).collect();
        Self::new(k, values, device)
    }

    /// Reads a proxy grid file: JSON `{"k": K, "values": [K² numbers]}`.
    pub fn from_json(file: &str, text: &str, device: &Device) -> Result<ProxyGrid> {
        let mut de = serde_json::Deserializer::from_str(text);
        let parsed: ProxyFile = serde_path_to_error::deserialize(&mut de)
            .map_err(|e| Error::Proxy { file: file.into(), message: format!("field `{}`: {}", e.path(), e.inner()) })?;
        let values = parsed.values.iter().map(|v| *v as f32).collect();
        Self::new(parsed.k, values, device).map_err(|e| Error::Proxy { file: file.into(), message: e.to_string() })
    }

    /// The grid as JSON (the format [`ProxyGrid::from_json`] reads).
    pub fn to_json(&self, predicate: Option<&str>, source: Option<&str>) -> String {
        let file = ProxyFile {
            k: self.k,
            values: self.values.iter().map(|v| *v as f64).collect(),
            predicate: predicate.map(str::to_string),
            source: source.map(str::to_string),
        };
        serde_json::to_string(&file).unwrap_or_default()
    }

    /// K.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The K² values in the order of Eq. 4.7.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Bilinear interpolation at offsets `x` [..., 2] → [...]; outside the grid the nearest
    /// edge value is used.
    pub fn interpolate(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let lead = dims[..dims.len() - 1].to_vec();
        let dtype = x.dtype();
        let k = self.k as f64;
        let x = x.to_dtype(DType::F32)?.flatten_to(dims.len() - 2)?; // [N, 2]
        // Continuous grid index: u = (Δ + 1)(K + 1)/2 − 1 ∈ [0, K − 1].
        let u = x.affine((k + 1.0) / 2.0, (k + 1.0) / 2.0 - 1.0)?.clamp(0.0, k - 1.0)?;
        let lo = u.floor()?.clamp(0.0, k - 2.0)?; // [N, 2]
        let frac = (&u - &lo)?;
        let (c0, r0) = (lo.narrow(D::Minus1, 0, 1)?.squeeze(D::Minus1)?, lo.narrow(D::Minus1, 1, 1)?.squeeze(D::Minus1)?);
        let (fx, fy) = (frac.narrow(D::Minus1, 0, 1)?.squeeze(D::Minus1)?, frac.narrow(D::Minus1, 1, 1)?.squeeze(D::Minus1)?);
        let at = |r: &Tensor, c: &Tensor| -> Result<Tensor> {
            let idx = ((r * k)? + c)?.to_dtype(DType::U32)?;
            Ok(self.tensor.index_select(&idx, 0)?)
        };
        let (r1, c1) = ((&r0 + 1.0)?, (&c0 + 1.0)?);
        let v00 = at(&r0, &c0)?;
        let v01 = at(&r0, &c1)?;
        let v10 = at(&r1, &c0)?;
        let v11 = at(&r1, &c1)?;
        let top = ((&v00 * fx.affine(-1.0, 1.0)?)? + (&v01 * &fx)?)?;
        let bottom = ((&v10 * fx.affine(-1.0, 1.0)?)? + (&v11 * &fx)?)?;
        let v = ((top * fy.affine(-1.0, 1.0)?)? + (bottom * &fy)?)?;
        Ok(v.reshape(lead)?.to_dtype(dtype)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_points_follow_eq_4_7() {
        let g = offset_grid(3);
        // 2/(K+1) = 0.5: offsets −0.5, 0, 0.5; i = 0 is (−0.5, −0.5), i = 4 is (0, 0), i = 5 is (0.5, 0).
        assert_eq!(g[0], [-0.5, -0.5]);
        assert_eq!(g[4], [0.0, 0.0]);
        assert_eq!(g[5], [0.5, 0.0]);
        assert_eq!(g[7], [0.0, 0.5]);
        assert!(offset_grid(49)[24 * 49 + 24].iter().all(|v| v.abs() < 1e-12), "zero offset on a 49-grid");
    }

    #[test]
    fn interpolation_is_exact_on_grid_points_and_bilinear_between() {
        let dev = Device::Cpu;
        // A linear function is reproduced exactly by bilinear interpolation inside the grid.
        let f = |x: f64, y: f64| 0.5 + 0.3 * x - 0.2 * y;
        let grid = ProxyGrid::from_fn(5, &dev, f).unwrap();
        let pts = [[0.1f32, -0.2], [-0.5, 0.5], [0.25, 0.3], [0.0, 0.0]];
        let x = Tensor::from_slice(&pts.concat(), (4, 2), &dev).unwrap();
        let v = grid.interpolate(&x).unwrap().to_vec1::<f32>().unwrap();
        for (p, got) in pts.iter().zip(v) {
            let want = f(p[0] as f64, p[1] as f64) as f32;
            assert!((got - want).abs() < 1e-5, "{p:?}: {got} vs {want}");
        }
        // Beyond the outermost grid point (±2/3 for K = 5) the edge value holds.
        let x = Tensor::from_slice(&[1.0f32, 0.0], (1, 2), &dev).unwrap();
        let v = grid.interpolate(&x).unwrap().to_vec1::<f32>().unwrap();
        assert!((v[0] - f(2.0 / 3.0, 0.0) as f32).abs() < 1e-5);
    }

    #[test]
    fn json_round_trip_and_errors() {
        let dev = Device::Cpu;
        let grid = ProxyGrid::from_fn(3, &dev, |x, _| (x + 1.0) / 2.0).unwrap();
        let back = ProxyGrid::from_json("p.json", &grid.to_json(Some("on_ladder"), None), &dev).unwrap();
        assert_eq!(back.values(), grid.values());
        let err = ProxyGrid::from_json("p.json", r#"{"k": 3, "values": [0.5]}"#, &dev).unwrap_err().to_string();
        assert!(err.contains("p.json") && err.contains("needs 9 values"), "{err}");
        let err = ProxyGrid::from_json("p.json", r#"{"k": 3, "vals": []}"#, &dev).unwrap_err().to_string();
        assert!(err.contains("unknown field `vals`"), "{err}");
    }
}
