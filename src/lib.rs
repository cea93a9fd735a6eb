//! groundrl: grounding relational concepts in neuro-symbolic reinforcement learning.
//!
//! A Rust re-implementation of BlendRL's hybrid agent with the thesis' extensions: spatial
//! predicates grounded by learned valuation functions (Eq. 4.5–4.6) and aligned with proxy
//! functions by the concept aligner (Eq. 4.7–4.9). Data flows one way: objects → valuations →
//! reasoning → policy.

pub mod agent;
pub mod aligner;
pub mod checkpoint;
pub mod emulator;
pub mod env;
pub mod eval;
pub mod config;
pub mod error;
pub mod fuzzy;
pub mod grounding;
pub mod heatmap;
pub mod layout;
pub mod logic;
pub mod objects;
pub mod ops;
pub mod logic_policy;
pub mod ppo;
pub mod provision;
pub mod proxy;
pub mod reasoning;
pub mod rng;
pub mod train;
pub mod tui;
pub mod valuation;

pub use error::{Error, Result};
