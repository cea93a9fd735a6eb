//! Benchmark (not a test) of the learner's kernels (project issue 5): the Nature CNN with our
//! convolution kernels (`groundrl::ops`, the code path the trainer runs) against candle's own
//! `conv2d`, interleaved call by call so that both sides see the same machine load.
//!
//! * `cnn_train`: one minibatch step at B = 640 — forward on 4×84×84 u8 frames (÷255 inside the
//!   network), loss mean(logits) + mean(value²), backward, an AdamW step;
//! * `cnn_infer`: the forward at B = 32.
//!
//! Prints one JSON line per workload: median milliseconds of ours (batch-parallel, the default),
//! of candle's, their ratio, and of our kernel with the gemm threaded instead of the batch.
//!
//! Run: `RAYON_NUM_THREADS=2 cargo bench --bench learner` (`LEARNER_REPS` sets the timed calls,
//! default 20, after 2 warm-up rounds).

use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use groundrl::agent::NatureCnn;
use groundrl::ops::ConvKernel;
use groundrl::rng::SplitMix64;

const KERNELS: [ConvKernel; 3] = [ConvKernel::Batch, ConvKernel::Candle, ConvKernel::Gemm];

fn frames(b: usize, rng: &mut SplitMix64) -> anyhow::Result<Tensor> {
    let v: Vec<u8> = (0..b * 4 * 84 * 84).map(|_| (rng.next_f64() * 256.0) as u8).collect();
    Ok(Tensor::from_vec(v, (b, 4, 84, 84), &Device::Cpu)?)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Runs `step` for every kernel in turn, `warmup + reps` rounds, and prints the medians.
fn measure(
    workload: &str,
    batch: usize,
    warmup: usize,
    reps: usize,
    mut step: impl FnMut(ConvKernel) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut times = vec![Vec::new(); KERNELS.len()];
    for round in 0..warmup + reps {
        for (i, &kernel) in KERNELS.iter().enumerate() {
            let t = Instant::now();
            step(kernel)?;
            if round >= warmup {
                times[i].push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    let [ours, candle, gemm] = [0, 1, 2].map(|i| median(times[i].clone()));
    println!(
        "{{\"workload\": \"{workload}\", \"batch\": {batch}, \"calls\": {reps}, \"threads\": {}, \"ours_ms\": {ours:.2}, \"candle_ms\": {candle:.2}, \"candle_over_ours\": {:.2}, \"ours_gemm_threaded_ms\": {gemm:.2}}}",
        rayon::current_num_threads(),
        candle / ours
    );
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let reps: usize = std::env::var("LEARNER_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let warmup = 2;
    let map = VarMap::new();
    let net = NatureCnn::new(VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu))?;
    let mut opt = AdamW::new(map.all_vars(), ParamsAdamW { lr: 2.5e-4, ..Default::default() })?;
    let mut rng = SplitMix64::new(0);

    let train = frames(640, &mut rng)?;
    measure("cnn_train", 640, warmup, reps, |kernel| {
        let (logits, value) = net.forward_with(&train, kernel)?;
        let loss = (logits.mean_all()? + value.sqr()?.mean_all()?)?;
        let grads = loss.backward()?;
        opt.step(&grads)?;
        Ok(())
    })?;

    let infer = frames(32, &mut rng)?;
    measure("cnn_infer", 32, warmup, reps, |kernel| {
        let (logits, value) = net.forward_with(&infer, kernel)?;
        std::hint::black_box((logits.to_vec2::<f32>()?, value.to_vec1::<f32>()?));
        Ok(())
    })?;
    Ok(())
}
