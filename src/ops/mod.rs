//! The learner's kernels (project issue 5): our own CPU kernels for the operations where
//! candle's CPU kernels are slow, written as candle custom ops so that candle's tensors,
//! autograd, `VarMap` and optimisers still do everything else.
//!
//! Each op runs our kernel for f32 tensors on the CPU and falls back to candle's own op on other
//! devices and dtypes (so the `cuda` feature keeps candle's CUDA kernels).

pub mod conv;

pub use conv::{conv2d, conv2d_with, ConvKernel};
