//! 2-D convolution without padding, dilation or groups (what the Nature CNN needs) as candle
//! custom ops.
//!
//! * forward: per sample, `col = im2col(x)` ([C·kh·kw, oh·ow]) and `y = w · col` with `w` viewed
//!   as [C_out, C·kh·kw], the bias (if any) written into `y` before the gemm accumulates;
//! * weight gradient: `dw = Σ_b dy_b · im2col(x_b)ᵀ` (a gemm per sample into a per-thread sum),
//!   bias gradient the row sums of `dy`;
//! * input gradient: `dcol = wᵀ · dy_b` followed by `col2im`, and only when the input is tracked
//!   by autograd — the frames fed to the Nature CNN are not, so the first layer never computes it
//!   (candle's own conv computes it always, with a gemm-free `conv_transpose2d`).
//!
//! Every gemm goes through the `gemm` crate candle itself uses. f32 tensors on the CPU use these
//! kernels; every other device or dtype falls back to candle's `Tensor::conv2d`.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, DType, Layout, Shape, Storage, Tensor};
use gemm::Parallelism;
use rayon::prelude::*;

use crate::error::{Error, Result};

/// Which kernel [`conv2d_with`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConvKernel {
    /// im2col + gemm with the batch spread over rayon's threads and a single-threaded gemm per
    /// sample (the default; also parallelises im2col/col2im). At 2 threads it measured about as
    /// fast as [`ConvKernel::Gemm`]: 4 % faster for the B = 640 training step, 8 % slower for
    /// the B = 32 forward, both within the noise of a shared machine (`benches/learner.rs`).
    #[default]
    Batch,
    /// im2col + gemm one sample after another, each gemm using rayon's threads.
    Gemm,
    /// candle's own `Tensor::conv2d` (plus a broadcast bias add), for comparison.
    Candle,
}

/// The sizes of one convolution.
#[derive(Debug, Clone, Copy)]
struct Geom {
    b: usize,
    c: usize,
    h: usize,
    w: usize,
    co: usize,
    kh: usize,
    kw: usize,
    s: usize,
    oh: usize,
    ow: usize,
}

impl Geom {
    /// Rows of the im2col matrix: C·kh·kw.
    fn k(&self) -> usize {
        self.c * self.kh * self.kw
    }

    /// Output positions per sample: oh·ow.
    fn n(&self) -> usize {
        self.oh * self.ow
    }

    /// Elements of one input sample.
    fn x_len(&self) -> usize {
        self.c * self.h * self.w
    }

    /// Elements of one output sample.
    fn y_len(&self) -> usize {
        self.co * self.n()
    }
}

/// A 2-D convolution of `x` [B, C, H, W] with `w` [C_out, C, kh, kw] and an optional bias
/// `[C_out]`, stride `stride` in both directions, no padding: [B, C_out, (H−kh)/s+1, (W−kw)/s+1].
///
/// The same as `x.conv2d(w, 0, stride, 1, 1)` plus the bias, but on the CPU in f32 with our
/// im2col/gemm kernels, which skip the input gradient when `x` is not tracked by autograd.
pub fn conv2d(x: &Tensor, w: &Tensor, b: Option<&Tensor>, stride: usize) -> Result<Tensor> {
    conv2d_with(x, w, b, stride, ConvKernel::default())
}

/// [`conv2d`] with the kernel chosen by `kernel` (for benchmarks and tests). Devices other than
/// the CPU and dtypes other than f32 always use candle's own op.
pub fn conv2d_with(x: &Tensor, w: &Tensor, b: Option<&Tensor>, stride: usize, kernel: ConvKernel) -> Result<Tensor> {
    let geom = geometry(x, w, b, stride)?;
    let cpu_f32 = |t: &Tensor| t.device().is_cpu() && t.dtype() == DType::F32;
    if kernel == ConvKernel::Candle || !cpu_f32(x) || !cpu_f32(w) || !b.is_none_or(cpu_f32) {
        let y = x.conv2d(w, 0, stride, 1, 1)?;
        return Ok(match b {
            Some(b) => y.broadcast_add(&b.reshape((1, geom.co, 1, 1))?)?,
            None => y,
        });
    }
    let op = Conv { g: geom, kernel };
    let (x, w) = (x.contiguous()?, w.contiguous()?);
    Ok(match b {
        Some(b) => x.apply_op3(&w, &b.contiguous()?, op)?,
        None => x.apply_op2(&w, op)?,
    })
}

/// Checks the shapes and derives the output size; rejects what the kernels do not support.
fn geometry(x: &Tensor, w: &Tensor, b: Option<&Tensor>, stride: usize) -> Result<Geom> {
    let invalid = |msg: String| Err(Error::Invalid(format!("conv2d: {msg}")));
    let (&[bs, c, h, wd], &[co, ci, kh, kw]) = (x.dims(), w.dims()) else {
        return invalid(format!(
            "expected input [B, C, H, W] and weight [C_out, C, kh, kw], got {:?} and {:?}",
            x.dims(),
            w.dims()
        ));
    };
    if ci != c {
        return invalid(format!(
            "the input has {c} channels but the weight {:?} expects {ci} (groups are not supported)",
            w.dims()
        ));
    }
    if stride == 0 {
        return invalid("stride must be at least 1".into());
    }
    if c == 0 || co == 0 || kh == 0 || kw == 0 {
        return invalid(format!("empty channels or kernel: input {:?}, weight {:?}", x.dims(), w.dims()));
    }
    if kh > h || kw > wd {
        return invalid(format!(
            "kernel {kh}×{kw} larger than the input {h}×{wd} (padding is not supported)"
        ));
    }
    if let Some(b) = b {
        if b.dims() != [co] {
            return invalid(format!("bias must be [{co}], got {:?}", b.dims()));
        }
    }
    let (oh, ow) = ((h - kh) / stride + 1, (wd - kw) / stride + 1);
    Ok(Geom { b: bs, c, h, w: wd, co, kh, kw, s: stride, oh, ow })
}

/// The custom op: (x, w) as a [`CustomOp2`], (x, w, bias) as a [`CustomOp3`].
struct Conv {
    g: Geom,
    kernel: ConvKernel,
}

impl Conv {
    fn parallel(&self) -> bool {
        self.kernel != ConvKernel::Gemm
    }
}

impl CustomOp2 for Conv {
    fn name(&self) -> &'static str {
        "groundrl-conv2d"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, w) = (slice(s1, l1, self.g.b * self.g.x_len())?, slice(s2, l2, self.g.co * self.g.k())?);
        let y = forward(&self.g, self.parallel(), x, w, None);
        Ok((CpuStorage::F32(y), (self.g.b, self.g.co, self.g.oh, self.g.ow).into()))
    }

    fn bwd(&self, x: &Tensor, w: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let (dx, dw, _) = backward(self, x, w, grad, [x.track_op(), w.track_op(), false])?;
        Ok((dx, dw))
    }
}

impl CustomOp3 for Conv {
    fn name(&self) -> &'static str {
        "groundrl-conv2d-bias"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, w) = (slice(s1, l1, self.g.b * self.g.x_len())?, slice(s2, l2, self.g.co * self.g.k())?);
        let bias = slice(s3, l3, self.g.co)?;
        let y = forward(&self.g, self.parallel(), x, w, Some(bias));
        Ok((CpuStorage::F32(y), (self.g.b, self.g.co, self.g.oh, self.g.ow).into()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (dx, dw, db) = backward(self, x, w, grad, [x.track_op(), w.track_op(), b.track_op()])?;
        let db = db.map(|db| Tensor::from_vec(db, b.shape(), b.device())).transpose()?;
        Ok((dx, dw, db))
    }
}

/// The f32 elements of a contiguous argument, checked to be `len` long.
fn slice<'a>(s: &'a CpuStorage, l: &Layout, len: usize) -> candle_core::Result<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((start, end)) if end - start == len => Ok(&data[start..end]),
        _ => candle_core::bail!("groundrl-conv2d: expected a contiguous argument of {len} elements, got {:?}", l),
    }
}

/// Gradients of x, w (tensors) and the bias (a vector), each only where asked for.
type Grads = (Option<Tensor>, Option<Tensor>, Option<Vec<f32>>);

/// The gradients the op's arguments need (`need` = [x, w, bias]); x and w as tensors, the bias
/// gradient as a vector for the caller to shape.
fn backward(
    op: &Conv,
    x: &Tensor,
    w: &Tensor,
    grad: &Tensor,
    need: [bool; 3],
) -> candle_core::Result<Grads> {
    if !need.iter().any(|&n| n) {
        return Ok((None, None, None));
    }
    let g = &op.g;
    let grad = grad.contiguous()?;
    let (dx, dw, db) = {
        let (gs, gl) = grad.storage_and_layout();
        let (xs, xl) = x.storage_and_layout();
        let (ws, wl) = w.storage_and_layout();
        let (Storage::Cpu(gs), Storage::Cpu(xs), Storage::Cpu(ws)) = (&*gs, &*xs, &*ws) else {
            candle_core::bail!("groundrl-conv2d: backward on a non-CPU tensor");
        };
        let dy = slice(gs, gl, g.b * g.y_len())?;
        let xv = slice(xs, xl, g.b * g.x_len())?;
        let wv = slice(ws, wl, g.co * g.k())?;
        let par = op.parallel();
        let dx = need[0].then(|| input_grad(g, par, wv, dy));
        let (dw, db) = if need[1] || need[2] { weight_grad(g, par, xv, dy, need[1], need[2]) } else { (None, None) };
        (dx, dw, db)
    };
    let dx = dx.map(|v| Tensor::from_vec(v, x.shape(), x.device())).transpose()?;
    let dw = dw.map(|v| Tensor::from_vec(v, w.shape(), w.device())).transpose()?;
    Ok((dx, dw, db))
}

/// The gemm's own threading when the batch is walked sequentially.
fn gemm_threads() -> Parallelism {
    match rayon::current_num_threads() {
        0 | 1 => Parallelism::None,
        n => Parallelism::Rayon(n),
    }
}

/// The forward pass on contiguous data: y [B, C_out, oh·ow].
fn forward(g: &Geom, parallel: bool, x: &[f32], w: &[f32], bias: Option<&[f32]>) -> Vec<f32> {
    let (k, n) = (g.k(), g.n());
    let mut y = vec![0f32; g.b * g.y_len()];
    let one = |col: &mut Vec<f32>, xb: &[f32], yb: &mut [f32], threads: Parallelism| {
        im2col(g, xb, col);
        if let Some(bias) = bias {
            yb.chunks_mut(n).zip(bias).for_each(|(row, &v)| row.fill(v));
        }
        // y_b [C_out, n] (+)= w [C_out, k] · col [k, n]
        sgemm((g.co, n, k), (yb, n, 1), bias.is_some(), (w, k, 1), (col, n, 1), threads);
    };
    if parallel {
        y.par_chunks_mut(g.y_len())
            .zip(x.par_chunks(g.x_len()))
            .for_each_init(|| vec![0f32; k * n], |col, (yb, xb)| one(col, xb, yb, Parallelism::None));
    } else {
        let mut col = vec![0f32; k * n];
        let threads = gemm_threads();
        y.chunks_mut(g.y_len()).zip(x.chunks(g.x_len())).for_each(|(yb, xb)| one(&mut col, xb, yb, threads));
    }
    y
}

/// The input gradient: per sample `dcol = wᵀ · dy_b`, then col2im.
fn input_grad(g: &Geom, parallel: bool, w: &[f32], dy: &[f32]) -> Vec<f32> {
    let (k, n) = (g.k(), g.n());
    let mut dx = vec![0f32; g.b * g.x_len()];
    let one = |dcol: &mut Vec<f32>, dyb: &[f32], dxb: &mut [f32], threads: Parallelism| {
        // dcol [k, n] = wᵀ [k, C_out] · dy_b [C_out, n]
        sgemm((k, n, g.co), (dcol, n, 1), false, (w, 1, k), (dyb, n, 1), threads);
        col2im(g, dcol, dxb);
    };
    if parallel {
        dx.par_chunks_mut(g.x_len())
            .zip(dy.par_chunks(g.y_len()))
            .for_each_init(|| vec![0f32; k * n], |dcol, (dxb, dyb)| one(dcol, dyb, dxb, Parallelism::None));
    } else {
        let mut dcol = vec![0f32; k * n];
        let threads = gemm_threads();
        dx.chunks_mut(g.x_len()).zip(dy.chunks(g.y_len())).for_each(|(dxb, dyb)| one(&mut dcol, dyb, dxb, threads));
    }
    dx
}

/// Per-thread sums of the weight gradient [C_out, k], the bias gradient `[C_out]` and an im2col
/// buffer.
struct Sums {
    dw: Vec<f32>,
    db: Vec<f32>,
    col: Vec<f32>,
}

/// The weight and bias gradients: `dw = Σ_b dy_b · im2col(x_b)ᵀ`, `db = Σ_b rowsum(dy_b)`.
fn weight_grad(g: &Geom, parallel: bool, x: &[f32], dy: &[f32], need_w: bool, need_b: bool) -> (Option<Vec<f32>>, Option<Vec<f32>>) {
    let (k, n) = (g.k(), g.n());
    let init = || Sums {
        dw: vec![0f32; if need_w { g.co * k } else { 0 }],
        db: vec![0f32; if need_b { g.co } else { 0 }],
        col: vec![0f32; if need_w { k * n } else { 0 }],
    };
    let one = |mut s: Sums, xb: &[f32], dyb: &[f32], threads: Parallelism| {
        if need_w {
            im2col(g, xb, &mut s.col);
            // dw [C_out, k] += dy_b [C_out, n] · colᵀ [n, k]
            sgemm((g.co, k, n), (&mut s.dw, k, 1), true, (dyb, n, 1), (&s.col, 1, n), threads);
        }
        if need_b {
            s.db.iter_mut().zip(dyb.chunks(n)).for_each(|(d, row)| *d += row.iter().sum::<f32>());
        }
        s
    };
    let sums = if parallel {
        x.par_chunks(g.x_len())
            .zip(dy.par_chunks(g.y_len()))
            .fold(init, |s, (xb, dyb)| one(s, xb, dyb, Parallelism::None))
            .reduce(init, |mut a, b| {
                a.dw.iter_mut().zip(&b.dw).for_each(|(a, b)| *a += b);
                a.db.iter_mut().zip(&b.db).for_each(|(a, b)| *a += b);
                a
            })
    } else {
        let threads = gemm_threads();
        x.chunks(g.x_len()).zip(dy.chunks(g.y_len())).fold(init(), |s, (xb, dyb)| one(s, xb, dyb, threads))
    };
    (need_w.then_some(sums.dw), need_b.then_some(sums.db))
}

/// Calls `f(row, dst_start, src_start)` for every im2col row segment: row `(c, i, j)` of the
/// column matrix, output row `oy`, which reads input elements `src_start + ox·s` for ox < ow.
#[inline]
fn for_each_segment(g: &Geom, mut f: impl FnMut(usize, usize)) {
    let n = g.n();
    for c in 0..g.c {
        for i in 0..g.kh {
            for j in 0..g.kw {
                let row = ((c * g.kh + i) * g.kw + j) * n;
                for oy in 0..g.oh {
                    f(row + oy * g.ow, c * g.h * g.w + (oy * g.s + i) * g.w + j);
                }
            }
        }
    }
}

/// col [k, n] from one input sample [C, H, W].
fn im2col(g: &Geom, x: &[f32], col: &mut [f32]) {
    let (ow, s) = (g.ow, g.s);
    let span = (ow - 1) * s + 1;
    for_each_segment(g, |dst, src| {
        let (d, v) = (&mut col[dst..dst + ow], &x[src..src + span]);
        if s == 1 {
            d.copy_from_slice(v);
        } else {
            d.iter_mut().zip(v.iter().step_by(s)).for_each(|(d, v)| *d = *v);
        }
    });
}

/// Adds col [k, n] back onto one input sample's gradient [C, H, W].
fn col2im(g: &Geom, col: &[f32], dx: &mut [f32]) {
    let (ow, s) = (g.ow, g.s);
    let span = (ow - 1) * s + 1;
    for_each_segment(g, |srcc, dst| {
        let (v, d) = (&col[srcc..srcc + ow], &mut dx[dst..dst + span]);
        d.iter_mut().step_by(s).zip(v).for_each(|(d, v)| *d += v);
    });
}

/// dst (+)= lhs · rhs for row-major-or-strided matrices: `(m, n, k)`, each matrix as (data, row
/// stride, column stride); `accumulate` adds to dst instead of overwriting it.
fn sgemm(
    (m, n, k): (usize, usize, usize),
    (dst, dst_rs, dst_cs): (&mut [f32], usize, usize),
    accumulate: bool,
    (lhs, lhs_rs, lhs_cs): (&[f32], usize, usize),
    (rhs, rhs_rs, rhs_cs): (&[f32], usize, usize),
    threads: Parallelism,
) {
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(0.0);
        }
        return;
    }
    let last = |rows: usize, cols: usize, rs: usize, cs: usize| (rows - 1) * rs + (cols - 1) * cs;
    assert!(
        last(m, n, dst_rs, dst_cs) < dst.len() && last(m, k, lhs_rs, lhs_cs) < lhs.len() && last(k, n, rhs_rs, rhs_cs) < rhs.len(),
        "sgemm operands out of bounds"
    );
    // SAFETY: the assertion above keeps every element the gemm touches inside the slices; dst is
    // borrowed mutably, so it aliases neither operand.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            dst_cs as isize,
            dst_rs as isize,
            accumulate,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            threads,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use candle_core::{Device, Var};

    /// A tensor of uniform values in [-1, 1).
    fn random(shape: &[usize], rng: &mut SplitMix64) -> Tensor {
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| (rng.next_f64() * 2.0 - 1.0) as f32).collect();
        Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
    }

    /// max |a − b| / max |b|.
    fn rel_err(a: &Tensor, b: &Tensor) -> f32 {
        assert_eq!(a.dims(), b.dims());
        let a: Vec<f32> = a.flatten_all().unwrap().to_vec1().unwrap();
        let b: Vec<f32> = b.flatten_all().unwrap().to_vec1().unwrap();
        let scale = b.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-12);
        a.iter().zip(&b).fold(0f32, |m, (a, b)| m.max((a - b).abs())) / scale
    }

    /// One case: `[b, c, h, w]`, `[co, kh, kw]`, stride; `transposed` feeds a non-contiguous
    /// input (a transposed [B, H, C, W] tensor).
    #[derive(Debug, Clone, Copy)]
    struct Case {
        x: [usize; 4],
        k: [usize; 3],
        s: usize,
        transposed: bool,
    }

    /// Values and the gradients w.r.t. x, w and bias against candle's conv2d, for every kernel
    /// and with and without bias.
    fn check(case: Case, seed: u64) {
        let mut rng = SplitMix64::new(seed);
        let [b, c, h, w] = case.x;
        let [co, kh, kw] = case.k;
        let xv = if case.transposed {
            Var::from_tensor(&random(&[b, h, c, w], &mut rng)).unwrap()
        } else {
            Var::from_tensor(&random(&[b, c, h, w], &mut rng)).unwrap()
        };
        let x = if case.transposed { xv.as_tensor().transpose(1, 2).unwrap() } else { xv.as_tensor().clone() };
        assert_eq!(x.is_contiguous(), !case.transposed || c == 1 || h == 1);
        let wv = Var::from_tensor(&random(&[co, c, kh, kw], &mut rng)).unwrap();
        let bv = Var::from_tensor(&random(&[co], &mut rng)).unwrap();
        let oh = (h - kh) / case.s + 1;
        let ow = (w - kw) / case.s + 1;
        let r = random(&[b, co, oh, ow], &mut rng);
        for with_bias in [false, true] {
            let bias = with_bias.then(|| bv.as_tensor());
            // candle 0.11's conv2d backward derives the output padding of its input gradient from
            // the height alone and fails when the rows and columns left over by the stride
            // differ (e.g. 17×13 with a 4×3 kernel at stride 2); its reference therefore sees the
            // input cropped to the rows and columns the convolution reads, which gives the same
            // values and, through `narrow`, the same (zero-padded) input gradient.
            let used = x.narrow(2, 0, (oh - 1) * case.s + kh).unwrap().narrow(3, 0, (ow - 1) * case.s + kw).unwrap();
            let run = |kernel| {
                let x = if kernel == ConvKernel::Candle { &used } else { &x };
                let y = conv2d_with(x, &wv, bias, case.s, kernel).unwrap();
                let grads = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
                let gb = grads.get(&bv).cloned();
                (y, grads.get(&xv).unwrap().clone(), grads.get(&wv).unwrap().clone(), gb)
            };
            let want = run(ConvKernel::Candle);
            assert_eq!(want.0.dims(), &[b, co, oh, ow]);
            for kernel in [ConvKernel::Batch, ConvKernel::Gemm] {
                let got = run(kernel);
                let ctx = format!("{case:?} bias {with_bias} {kernel:?}");
                assert!(rel_err(&got.0, &want.0) <= 1e-4, "{ctx}: values {}", rel_err(&got.0, &want.0));
                assert!(rel_err(&got.1, &want.1) <= 1e-4, "{ctx}: dx {}", rel_err(&got.1, &want.1));
                assert!(rel_err(&got.2, &want.2) <= 1e-4, "{ctx}: dw {}", rel_err(&got.2, &want.2));
                match (&got.3, &want.3) {
                    (Some(g), Some(w)) => assert!(rel_err(g, w) <= 1e-4, "{ctx}: db {}", rel_err(g, w)),
                    (None, None) => assert!(!with_bias),
                    _ => panic!("{ctx}: bias gradient present on one side only"),
                }
            }
        }
    }

    #[test]
    fn matches_candle_on_fixed_shapes() {
        let cases = [
            // batch 1, kernel size 1
            Case { x: [1, 1, 5, 5], k: [1, 1, 1], s: 1, transposed: false },
            Case { x: [2, 3, 7, 9], k: [4, 3, 3], s: 1, transposed: false },
            // odd sizes, rectangular kernel, stride 2
            Case { x: [3, 4, 17, 13], k: [5, 4, 3], s: 2, transposed: false },
            // the Nature CNN's first layer shape (fewer channels), stride 4
            Case { x: [2, 4, 84, 84], k: [6, 8, 8], s: 4, transposed: false },
            // stride 3 with leftover rows/columns, batch 1
            Case { x: [1, 5, 11, 10], k: [3, 3, 2], s: 3, transposed: false },
            // kernel size 1 with stride 2
            Case { x: [2, 6, 9, 9], k: [7, 1, 1], s: 2, transposed: false },
            // kernel as large as the input
            Case { x: [2, 3, 5, 4], k: [2, 5, 4], s: 1, transposed: false },
            // the Nature CNN's second and third layers
            Case { x: [2, 32, 20, 20], k: [64, 4, 4], s: 2, transposed: false },
            Case { x: [3, 64, 9, 9], k: [64, 3, 3], s: 1, transposed: false },
            // non-contiguous input
            Case { x: [2, 3, 8, 7], k: [4, 3, 2], s: 2, transposed: true },
            Case { x: [1, 4, 9, 9], k: [2, 1, 1], s: 1, transposed: true },
        ];
        for (i, case) in cases.into_iter().enumerate() {
            check(case, 100 + i as u64);
        }
    }

    #[test]
    fn matches_candle_on_random_shapes() {
        let mut rng = SplitMix64::new(7);
        let mut pick = |lo: usize, hi: usize| lo + (rng.next_f64() * (hi - lo + 1) as f64) as usize % (hi - lo + 1);
        for seed in 0..16 {
            let (kh, kw) = (pick(1, 5), pick(1, 5));
            let case = Case {
                x: [pick(1, 4), pick(1, 6), kh + pick(0, 12), kw + pick(0, 12)],
                k: [pick(1, 7), kh, kw],
                s: pick(1, 4),
                transposed: seed % 4 == 3,
            };
            check(case, seed);
        }
    }

    #[test]
    fn no_input_gradient_for_an_untracked_input() {
        let mut rng = SplitMix64::new(3);
        // Frames as the Nature CNN gets them: computed from data, tracked by nothing.
        let frames = (random(&[2, 4, 20, 20], &mut rng) * 255.0).unwrap();
        let x = (&frames / 255.0).unwrap();
        assert!(!x.track_op());
        let w = Var::from_tensor(&random(&[3, 4, 8, 8], &mut rng)).unwrap();
        let b = Var::from_tensor(&random(&[3], &mut rng)).unwrap();
        for kernel in [ConvKernel::Batch, ConvKernel::Gemm] {
            let y = conv2d_with(&x, &w, Some(&b), 4, kernel).unwrap();
            let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            assert!(grads.get(&x).is_none(), "{kernel:?} computed an input gradient");
            assert!(grads.get(&w).is_some() && grads.get(&b).is_some());
            let y = conv2d_with(&x, &w, None, 4, kernel).unwrap();
            let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            assert!(grads.get(&x).is_none(), "{kernel:?} computed an input gradient");
            assert!(grads.get(&w).is_some());
        }
        // candle's own op does compute it, which is what the check above would catch.
        let y = conv2d_with(&x, &w, Some(&b), 4, ConvKernel::Candle).unwrap();
        let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
        assert!(grads.get(&x).is_some());
    }

    #[test]
    fn frozen_weights_get_no_gradient() {
        let mut rng = SplitMix64::new(4);
        let x = Var::from_tensor(&random(&[2, 3, 9, 9], &mut rng)).unwrap();
        let w = random(&[4, 3, 3, 3], &mut rng);
        let b = random(&[4], &mut rng);
        let y = conv2d(&x, &w, Some(&b), 2).unwrap();
        let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
        assert!(grads.get(&x).is_some());
        assert!(grads.get(&w).is_none() && grads.get(&b).is_none());
    }

    #[test]
    fn rejects_unsupported_configurations() {
        let mut rng = SplitMix64::new(5);
        let x = random(&[1, 3, 8, 8], &mut rng);
        let w = random(&[2, 3, 3, 3], &mut rng);
        assert!(conv2d(&x, &w, None, 0).is_err(), "stride 0");
        assert!(conv2d(&x, &random(&[2, 4, 3, 3], &mut rng), None, 1).is_err(), "channels / groups");
        assert!(conv2d(&x, &random(&[2, 3, 9, 3], &mut rng), None, 1).is_err(), "kernel larger than the input");
        assert!(conv2d(&x.squeeze(0).unwrap(), &w, None, 1).is_err(), "rank 3 input");
        assert!(conv2d(&x, &w, Some(&random(&[3], &mut rng)), 1).is_err(), "bias size");
        assert!(conv2d(&x, &w, None, 1).is_ok());
    }

    #[test]
    fn other_dtypes_fall_back_to_candle() {
        let mut rng = SplitMix64::new(6);
        let x = random(&[2, 3, 8, 8], &mut rng).to_dtype(DType::F64).unwrap();
        let w = random(&[2, 3, 3, 3], &mut rng).to_dtype(DType::F64).unwrap();
        let got = conv2d(&x, &w, None, 2).unwrap();
        assert_eq!(got.dtype(), DType::F64);
        let want = x.conv2d(&w, 0, 2, 1, 1).unwrap();
        let diff = (got - want).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f64>().unwrap();
        assert!(diff < 1e-12);
    }
}
