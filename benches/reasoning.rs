//! Benchmark (not a test): one forward + backward pass of the Kangaroo policy program with
//! learned valuations for B = 1024 states, median over 30 runs after 5 warm-up runs.
//!
//! Run: `cargo bench --bench reasoning`

use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use groundrl::config::Config;
use groundrl::logic_policy::{LogicModule, Role};

fn main() -> anyhow::Result<()> {
    let config = Config::builtin("kangaroo")?;
    let module = LogicModule::new(&config, Role::Policy, &Device::Cpu, DType::F32)?;
    module.valuations.reseed(0)?;
    let b = 1024;
    let e = config.layout.num_rows();
    // Random players and the level-0 ladders.
    let mut s = vec![0f32; b * e * 4];
    for i in 0..b {
        let base = i * e * 4;
        let x = 16.0 + (i * 37 % 128) as f32;
        let y = 20.0 + (i * 53 % 160) as f32;
        s[base..base + 4].copy_from_slice(&[1.0, x, y, 4.0]);
        for (j, (lx, ly)) in [(136.0, 149.0), (24.0, 102.0), (136.0, 54.0)].iter().enumerate() {
            let r = base + (14 + j) * 4;
            s[r..r + 4].copy_from_slice(&[1.0, *lx, *ly, 0.0]);
        }
    }
    let states = Tensor::from_vec(s, (b, e, 4), &Device::Cpu)?;
    let step = || -> anyhow::Result<f64> {
        let t = Instant::now();
        let probs = module.forward(&states)?.probs;
        let loss = probs.narrow(1, 2, 3)?.clamp(1e-8, 1.0)?.log()?.mean_all()?.neg()?;
        let grads = loss.backward()?;
        std::hint::black_box(grads);
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    for _ in 0..5 {
        step()?;
    }
    let mut times: Vec<f64> = (0..30).map(|_| step()).collect::<anyhow::Result<_>>()?;
    times.sort_by(|a, b| a.total_cmp(b));
    println!(
        "{{\"workload\": \"logic\", \"program\": \"kangaroo policy (thesis)\", \"batch\": {b}, \"median_ms\": {:.3}, \"min_ms\": {:.3}, \"max_ms\": {:.3}}}",
        times[times.len() / 2],
        times[0],
        times[times.len() - 1]
    );
    Ok(())
}
