//! Checkpoints: all learnable parameters, by parameter group, in one safetensors file together
//! with the config that produced them. Loading refuses a checkpoint whose game, object layout,
//! programs or parameter shapes do not match the config, saying what differs. Writes are atomic
//! (a temporary file renamed into place), so a crash never leaves a half-written checkpoint.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::VarMap;
use safetensors::SafeTensors;
use sha2::{Digest, Sha256};

use crate::config::Config;
use crate::error::{Error, Result};

const FORMAT: &str = "groundrl-checkpoint-1";
const BLOB: &str = "blob";

/// What a config fixes about the parameters: compared on load.
fn fingerprint(config: &Config) -> BTreeMap<String, String> {
    let program_hash = |p: &crate::logic::Program| {
        let text: Vec<String> = (0..p.clauses.len()).map(|i| p.clause_text(i)).collect();
        hex(&Sha256::digest(text.join("\n").as_bytes()))[..16].to_string()
    };
    let mut m = BTreeMap::new();
    m.insert("game".into(), config.spec.game.clone());
    m.insert("layout".into(), config.layout.categories().iter().map(|c| format!("{}×{}", c.name, c.count)).collect::<Vec<_>>().join(","));
    m.insert("policy program".into(), program_hash(&config.policy));
    m.insert("blending program".into(), program_hash(&config.blending));
    m
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Saves the parameter groups `groups` (name → parameters) with the config and extra metadata.
pub fn save(path: &Path, config: &Config, groups: &[(&str, &VarMap)], extra: &BTreeMap<String, String>) -> Result<()> {
    save_with_blobs(path, config, groups, extra, &[])
}

/// As [`save`], also storing named byte blobs (e.g. the environments' state) as `blob/NAME`.
pub fn save_with_blobs(
    path: &Path,
    config: &Config,
    groups: &[(&str, &VarMap)],
    extra: &BTreeMap<String, String>,
    blobs: &[(&str, &[u8])],
) -> Result<()> {
    let mut tensors: Vec<(String, Tensor)> = Vec::new();
    for (name, bytes) in blobs {
        tensors.push((format!("{BLOB}/{name}"), Tensor::from_slice(bytes, bytes.len(), &candle_core::Device::Cpu)?));
    }
    for (group, map) in groups {
        let data = map.data().lock().map_err(|_| Error::Invalid("parameter map poisoned".into()))?;
        for (name, var) in data.iter() {
            tensors.push((format!("{group}/{name}"), var.as_tensor().clone()));
        }
    }
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let mut meta: HashMap<String, String> = HashMap::new();
    meta.insert("format".into(), FORMAT.into());
    meta.insert("config".into(), config.to_yaml()?);
    meta.insert("fingerprint".into(), serde_json::to_string(&fingerprint(config)).unwrap_or_default());
    for (k, v) in extra {
        meta.insert(format!("extra.{k}"), v.clone());
    }
    let bytes = safetensors::serialize(tensors.iter().map(|(n, t)| (n.as_str(), t)), Some(meta))
        .map_err(|e| Error::Checkpoint { file: path.display().to_string(), message: e.to_string() })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = path.with_extension("safetensors.tmp");
    std::fs::write(&tmp, &bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))?;
    Ok(())
}

/// A checkpoint read from disk.
#[derive(Debug)]
pub struct Loaded {
    /// The YAML of the config it was saved with.
    pub config_yaml: String,
    /// Extra metadata given to [`save`].
    pub extra: BTreeMap<String, String>,
    /// Byte blobs given to [`save_with_blobs`].
    pub blobs: BTreeMap<String, Vec<u8>>,
}

/// Loads a checkpoint into the parameter groups `groups`, after checking that it matches
/// `config` and holds exactly the parameters of those groups with the same shapes.
pub fn load(path: &Path, config: &Config, groups: &[(&str, &VarMap)], device: &Device) -> Result<Loaded> {
    let file = path.display().to_string();
    let err = |message: String| Error::Checkpoint { file: file.clone(), message };
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| err(format!("not a safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| err(e.to_string()))?;
    let meta = header.metadata().clone().unwrap_or_default();
    if meta.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(err(format!("not a groundrl checkpoint (expected format '{FORMAT}')")));
    }
    let saved: BTreeMap<String, String> = meta
        .get("fingerprint")
        .and_then(|f| serde_json::from_str(f).ok())
        .ok_or_else(|| err("has no readable fingerprint".into()))?;
    let want_all = fingerprint(config);
    for key in ["game", "layout", "policy program", "blending program"] {
        let want = want_all.get(key).cloned().unwrap_or_default();
        let got = saved.get(key).cloned().unwrap_or_default();
        if got != want {
            return Err(err(format!(
                "was saved with a different {key} ('{got}') than the config {} has ('{want}'); load it with the config it was trained with",
                config.file
            )));
        }
    }
    let mut expected = std::collections::BTreeSet::new();
    for (group, map) in groups {
        let data = map.data().lock().map_err(|_| Error::Invalid("parameter map poisoned".into()))?;
        for (name, var) in data.iter() {
            let key = format!("{group}/{name}");
            let view = st.tensor(&key).map_err(|_| err(format!("lacks parameter '{key}' that the config needs")))?;
            if view.shape() != var.dims() {
                return Err(err(format!("parameter '{key}' has shape {:?}, the config needs {:?}", view.shape(), var.dims())));
            }
            let t = candle_core::safetensors::Load::load(&view, device)?.to_dtype(var.dtype())?;
            var.set(&t)?;
            expected.insert(key);
        }
    }
    let group_names: Vec<&str> = groups.iter().map(|(g, _)| *g).collect();
    if let Some(extra) = st.names().into_iter().find(|n| {
        n.split_once('/').is_some_and(|(g, _)| group_names.contains(&g)) && !expected.contains(*n)
    }) {
        return Err(err(format!("has parameter '{extra}' that the config does not define")));
    }
    let extra = meta.iter().filter_map(|(k, v)| k.strip_prefix("extra.").map(|k| (k.to_string(), v.clone()))).collect();
    let mut blobs = BTreeMap::new();
    for (name, view) in st.tensors() {
        if let Some(blob) = name.strip_prefix(&format!("{BLOB}/")) {
            if view.dtype() != safetensors::Dtype::U8 {
                return Err(err(format!("blob '{blob}' is not a byte tensor")));
            }
            blobs.insert(blob.to_string(), view.data().to_vec());
        }
    }
    Ok(Loaded { config_yaml: meta.get("config").cloned().unwrap_or_default(), extra, blobs })
}
