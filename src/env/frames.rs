//! The neural observation of the CNN (Table 5.1; blendrl.md §5.3): the pixel-wise maximum of
//! the last two RGB frames of a step, resized to 84×84 with area interpolation, converted to
//! grayscale (ITU-R 601 weights, as OpenCV), and stacked over the last 4 steps. Produced only
//! when the agent needs it (stage 1 needs no frames).

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::emulator::{SCREEN_HEIGHT, SCREEN_WIDTH};

/// Settings of the neural observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Side of the square observation (84).
    #[serde(default = "default_size")]
    pub size: usize,
    /// Number of stacked observations (4).
    #[serde(default = "default_stack")]
    pub stack: usize,
    /// Max-pool the last two frames of a step (removes Atari flicker).
    #[serde(default = "yes")]
    pub max_pool: bool,
}

fn default_size() -> usize {
    84
}
fn default_stack() -> usize {
    4
}
fn yes() -> bool {
    true
}

impl Default for FrameSpec {
    fn default() -> Self {
        FrameSpec { size: default_size(), stack: default_stack(), max_pool: true }
    }
}

/// Area-interpolation weights from `from` pixels to `to` pixels: for each output pixel the
/// covered input pixels with their fractional coverage, normalised to sum 1.
fn area_weights(from: usize, to: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = from as f64 / to as f64;
    (0..to)
        .map(|o| {
            let (lo, hi) = (o as f64 * scale, (o + 1) as f64 * scale);
            let mut w = Vec::new();
            let mut i = lo.floor() as usize;
            while (i as f64) < hi && i < from {
                let cover = (hi.min(i as f64 + 1.0) - lo.max(i as f64)).max(0.0);
                if cover > 1e-9 {
                    w.push((i, (cover / scale) as f32));
                }
                i += 1;
            }
            w
        })
        .collect()
}

/// Builds stacked observations from screens.
#[derive(Debug, Clone)]
pub struct FrameStack {
    spec: FrameSpec,
    rows: Vec<Vec<(usize, f32)>>,
    cols: Vec<Vec<(usize, f32)>>,
    stack: VecDeque<Vec<u8>>,
}

impl FrameStack {
    /// An empty stack.
    pub fn new(spec: &FrameSpec) -> FrameStack {
        FrameStack {
            spec: spec.clone(),
            rows: area_weights(SCREEN_HEIGHT, spec.size),
            cols: area_weights(SCREEN_WIDTH, spec.size),
            stack: VecDeque::with_capacity(spec.stack),
        }
    }

    /// One observation from the last two RGB screens (210×160×3 each): max, resize, gray.
    pub fn observe(&self, last: &[u8], before: Option<&[u8]>) -> Vec<u8> {
        let pooled: Vec<u8> = match (self.spec.max_pool, before) {
            (true, Some(b)) => last.iter().zip(b).map(|(x, y)| *x.max(y)).collect(),
            _ => last.to_vec(),
        };
        let s = self.spec.size;
        // Resize each channel with area interpolation (rows, then columns), then gray.
        let mut tmp = vec![0f32; s * SCREEN_WIDTH * 3];
        for (r, ws) in self.rows.iter().enumerate() {
            for &(i, w) in ws {
                let src = &pooled[i * SCREEN_WIDTH * 3..(i + 1) * SCREEN_WIDTH * 3];
                let dst = &mut tmp[r * SCREEN_WIDTH * 3..(r + 1) * SCREEN_WIDTH * 3];
                for (d, v) in dst.iter_mut().zip(src) {
                    *d += w * *v as f32;
                }
            }
        }
        let mut out = vec![0u8; s * s];
        for r in 0..s {
            for (c, ws) in self.cols.iter().enumerate() {
                let mut rgb = [0f32; 3];
                for &(j, w) in ws {
                    let px = &tmp[(r * SCREEN_WIDTH + j) * 3..(r * SCREEN_WIDTH + j) * 3 + 3];
                    for k in 0..3 {
                        rgb[k] += w * px[k];
                    }
                }
                let rgb = rgb.map(|v| v.round().clamp(0.0, 255.0));
                let gray = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
                out[r * s + c] = gray.round().clamp(0.0, 255.0) as u8;
            }
        }
        out
    }

    /// Starts an episode: the stack is filled with copies of the first observation.
    pub fn reset(&mut self, obs: Vec<u8>) {
        self.stack.clear();
        for _ in 1..self.spec.stack {
            self.stack.push_back(obs.clone());
        }
        self.stack.push_back(obs);
    }

    /// Pushes the newest observation.
    pub fn push(&mut self, obs: Vec<u8>) {
        if self.stack.len() == self.spec.stack {
            self.stack.pop_front();
        }
        self.stack.push_back(obs);
    }

    /// The observations held, oldest first (for snapshots).
    pub fn observations(&self) -> Vec<Vec<u8>> {
        self.stack.iter().cloned().collect()
    }

    /// Replaces the observations held (a snapshot's [`FrameStack::observations`]); refuses more
    /// than `stack` of them or one that is not `size`×`size` bytes, leaving the stack unchanged.
    pub fn set_observations(&mut self, observations: Vec<Vec<u8>>) -> Result<(), String> {
        let len = self.spec.size * self.spec.size;
        if observations.len() > self.spec.stack {
            return Err(format!("{} stacked observations, at most {} expected", observations.len(), self.spec.stack));
        }
        if let Some(o) = observations.iter().find(|o| o.len() != len) {
            return Err(format!("a stacked observation has {} bytes, expected {len}", o.len()));
        }
        self.stack = observations.into();
        Ok(())
    }

    /// The stacked observation, oldest first: [stack, size, size] bytes.
    pub fn stacked(&self) -> Vec<u8> {
        self.stack.iter().flatten().copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_weights_cover_every_input_once() {
        for (from, to) in [(210, 84), (160, 84), (8, 4)] {
            let w = area_weights(from, to);
            let mut cover = vec![0f64; from];
            for ws in &w {
                let s: f32 = ws.iter().map(|x| x.1).sum();
                assert!((s - 1.0).abs() < 1e-5);
                for &(i, x) in ws {
                    cover[i] += x as f64 * from as f64 / to as f64;
                }
            }
            assert!(cover.iter().all(|c| (c - 1.0).abs() < 1e-4), "{from}->{to}");
        }
    }

    #[test]
    fn observation_of_a_uniform_screen_is_its_gray_value() {
        let fs = FrameStack::new(&FrameSpec::default());
        let screen = [100u8, 150, 200].repeat(SCREEN_HEIGHT * SCREEN_WIDTH);
        let obs = fs.observe(&screen, None);
        // 0.299·100 + 0.587·150 + 0.114·200 = 140.75 → 141.
        assert_eq!(obs.len(), 84 * 84);
        assert!(obs.iter().all(|v| *v == 141));
        // Max-pooling takes the brighter of two frames.
        let dark = vec![0u8; SCREEN_HEIGHT * SCREEN_WIDTH * 3];
        assert!(fs.observe(&dark, Some(&screen)).iter().all(|v| *v == 141));
    }

    #[test]
    fn stacking_keeps_the_last_four() {
        let mut fs = FrameStack::new(&FrameSpec { size: 1, stack: 4, max_pool: true });
        fs.reset(vec![1]);
        assert_eq!(fs.stacked(), vec![1, 1, 1, 1]);
        fs.push(vec![2]);
        fs.push(vec![3]);
        assert_eq!(fs.stacked(), vec![1, 1, 2, 3]);
        fs.push(vec![4]);
        fs.push(vec![5]);
        assert_eq!(fs.stacked(), vec![2, 3, 4, 5]);
    }
}
