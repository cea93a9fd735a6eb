//! Proxy functions g^p of the concept aligner (Section 4.2.3) and where each predicate's proxy
//! comes from. Of the three kinds the thesis names, this module builds kind (2), **primitive
//! functions** ([`primitive`]): predefined spatial concepts (left of, right of, above, below,
//! on, close by) parameterised only by the object sizes of the config, chosen per predicate.
//! Kind (3), LLM-generated code, arrives as grid files ([`ProxyGrid::from_json`]).
//!
//! In the config, `aligner.proxies` is either a folder holding one `<predicate>.json` grid per
//! learned predicate, or a map from predicate to source:
//!
//! ```yaml
//! aligner:
//!   proxies:
//!     on_ladder: { primitive: on }
//!     close_by_monkey: { primitive: close_by, distance: 20 }
//!     left_of_ladder: { file: proxies/claude/left_of_ladder.json }
//! ```
//!
//! A primitive takes the sizes of its predicate's two argument types from `objects[i].size`
//! (a union type such as `enemy = shark | submarine` takes the largest width and height of its
//! members). Learned predicates missing from the map are not aligned; entries for predicates
//! whose valuation is not learned are ignored by the aligner.

pub mod primitive;

use std::collections::BTreeMap;
use std::fmt;

use candle_core::Device;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

pub use primitive::{Primitive, PrimitiveProxy, DEFAULT_EDGE};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::logic::{Program, STATE_TYPE};
use crate::valuation::{ProxyGrid, KNOWN_EXACT, KNOWN_HANDCRAFTED};

/// Where the proxy of one predicate comes from (a value of the `aligner.proxies` map).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSource", into = "RawSource")]
pub enum ProxySource {
    /// `{primitive: NAME, distance: D, edge: T, aligned: B}`: a primitive function.
    Primitive(PrimitiveProxy),
    /// `{file: PATH}`: a grid JSON ([`ProxyGrid::from_json`]), relative to the config.
    File(String),
}

/// The YAML form of a [`ProxySource`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSource {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    primitive: Option<Primitive>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    distance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    edge: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    aligned: Option<bool>,
}

impl TryFrom<RawSource> for ProxySource {
    type Error = String;

    fn try_from(raw: RawSource) -> Result<Self, String> {
        match (raw.primitive, raw.file) {
            (Some(primitive), None) => {
                let p = PrimitiveProxy { primitive, distance: raw.distance, edge: raw.edge, aligned: raw.aligned };
                p.validate()?;
                Ok(ProxySource::Primitive(p))
            }
            (None, Some(file)) => {
                if raw.distance.is_some() || raw.edge.is_some() || raw.aligned.is_some() {
                    return Err("distance, edge and aligned are parameters of a primitive, not of a {file: PATH} proxy".into());
                }
                Ok(ProxySource::File(file))
            }
            (Some(_), Some(_)) => Err("give either `primitive` or `file`, not both".into()),
            (None, None) => Err("a proxy source is {primitive: NAME} (left_of, right_of, above, below, on, close_by) or {file: PATH}".into()),
        }
    }
}

impl From<ProxySource> for RawSource {
    fn from(s: ProxySource) -> RawSource {
        match s {
            ProxySource::Primitive(p) => RawSource {
                primitive: Some(p.primitive),
                file: None,
                distance: p.distance,
                edge: p.edge,
                aligned: p.aligned,
            },
            ProxySource::File(file) => RawSource { primitive: None, file: Some(file), distance: None, edge: None, aligned: None },
        }
    }
}

/// The `aligner.proxies` setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ProxiesSpec {
    /// A folder (relative to the config) with one grid `<predicate>.json` per learned predicate.
    Folder(String),
    /// The proxy source of each predicate.
    Map(BTreeMap<String, ProxySource>),
}

impl<'de> Deserialize<'de> for ProxiesSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        // Hand-written rather than `untagged`, so that errors inside a map entry (an unknown
        // primitive, a bad parameter) keep their message and field path.
        struct ProxiesVisitor;

        impl<'de> Visitor<'de> for ProxiesVisitor {
            type Value = ProxiesSpec;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a folder of <predicate>.json grids, or a map from predicate to {primitive: NAME} or {file: PATH}")
            }

            fn visit_str<E: de::Error>(self, v: &str) -> Result<ProxiesSpec, E> {
                Ok(ProxiesSpec::Folder(v.to_string()))
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ProxiesSpec, A::Error> {
                let mut out = BTreeMap::new();
                while let Some(predicate) = map.next_key::<String>()? {
                    let source: ProxySource = map.next_value()?;
                    if out.insert(predicate.clone(), source).is_some() {
                        return Err(de::Error::custom(format!("predicate '{predicate}' is listed twice")));
                    }
                }
                Ok(ProxiesSpec::Map(out))
            }
        }

        deserializer.deserialize_any(ProxiesVisitor)
    }
}

/// The field of a predicate's entry, `aligner.proxies.<predicate>`.
fn field(predicate: &str) -> String {
    format!("aligner.proxies.{predicate}")
}

/// The program declaring an extensional predicate, and the predicate's argument types.
fn declaration<'a>(config: &'a Config, predicate: &str) -> Option<(&'a Program, &'a [String])> {
    [&config.policy, &config.blending].into_iter().find_map(|program| {
        program.extensional().find(|p| p.name == predicate).map(|p| (program, p.arg_types.as_slice()))
    })
}

/// The sizes [w, h] of the two argument types of a binary spatial predicate, from the
/// `size` of their categories (a union type: the largest width and height of its members).
/// A missing size is an error naming `objects[i].size`.
pub fn argument_sizes(config: &Config, predicate: &str) -> Result<[[f64; 2]; 2]> {
    let (program, types) = declaration(config, predicate).ok_or_else(|| {
        Error::config(&config.file, field(predicate), "no program has this extensional predicate")
    })?;
    if types.len() != 2 || types.iter().any(|t| t == STATE_TYPE) {
        return Err(Error::config(&config.file, field(predicate), format!(
            "primitive proxies relate two objects, but '{predicate}' takes ({})", types.join(", "))));
    }
    let mut sizes = [[0.0f64; 2]; 2];
    for (slot, type_name) in sizes.iter_mut().zip(types) {
        let members: Vec<&str> = match program.unions.iter().find(|(name, _)| name == type_name) {
            Some((_, members)) => members.iter().map(String::as_str).collect(),
            None => vec![type_name.as_str()],
        };
        for member in members {
            let category = config.layout.category(member).ok_or_else(|| {
                Error::config(&config.file, field(predicate), format!("the layout has no object type '{member}'"))
            })?;
            let [w, h] = category.size.ok_or_else(|| {
                let i = config.layout.category_index(member).unwrap_or_default();
                Error::config(&config.file, format!("objects[{i}].size"), format!(
                    "{} has no size, but the primitive proxy of {} needs it; write size: [w, h] in points (OCAtari's w, h)",
                    category.name, field(predicate)))
            })?;
            *slot = [slot[0].max(w), slot[1].max(h)];
        }
    }
    Ok(sizes)
}

/// The proxy grid of `predicate` from `source` on the K×K grid of Eq. 4.7.
pub fn proxy_grid(config: &Config, predicate: &str, source: &ProxySource, k: usize, device: &Device) -> Result<ProxyGrid> {
    match source {
        ProxySource::Primitive(p) => {
            let [a, b] = argument_sizes(config, predicate)?;
            p.grid(k, &config.spec.scene, a, b, device)
                .map_err(|e| Error::config(&config.file, field(predicate), e.to_string()))
        }
        ProxySource::File(path) => {
            let (file, text) = config.read_relative(&field(predicate), path)?;
            ProxyGrid::from_json(&file, &text, device)
        }
    }
}

/// The proxy grid the config's `aligner.proxies` gives `predicate` (from its folder or its map),
/// or `None` when it gives none.
pub fn configured_proxy(config: &Config, predicate: &str, k: usize, device: &Device) -> Result<Option<ProxyGrid>> {
    match &config.spec.aligner.proxies {
        None => Ok(None),
        Some(ProxiesSpec::Folder(dir)) => {
            let rel = format!("{}/{predicate}.json", dir.trim_end_matches('/'));
            let (file, text) = config.read_relative("aligner.proxies", &rel)?;
            Ok(Some(ProxyGrid::from_json(&file, &text, device)?))
        }
        Some(ProxiesSpec::Map(map)) => map.get(predicate).map(|source| proxy_grid(config, predicate, source, k, device)).transpose(),
    }
}

/// Checks a config's `aligner.proxies` map when the config loads: every entry names a
/// predicate some program uses (or a known built-in name, as for `valuations`), binary over
/// objects, and every primitive finds the sizes it needs. Files are read when the aligner is
/// built.
pub fn check_proxies(config: &Config) -> Result<()> {
    let Some(ProxiesSpec::Map(map)) = &config.spec.aligner.proxies else { return Ok(()) };
    for (predicate, source) in map {
        if declaration(config, predicate).is_none() {
            let known = KNOWN_HANDCRAFTED.contains(&predicate.as_str()) || KNOWN_EXACT.contains(&predicate.as_str());
            if known {
                continue;
            }
            return Err(Error::config(
                &config.file,
                field(predicate),
                "no program uses this predicate and no built-in valuation has this name (a typo?)",
            ));
        }
        if let ProxySource::Primitive(_) = source {
            argument_sizes(config, predicate)?;
        }
    }
    Ok(())
}

/// The proxy file of each learned predicate of `config` that can be edited, or why not: a
/// `{file: PATH}` entry or a grid in a proxy folder, relative to a config on disk.
pub fn editable_proxies(config: &Config) -> BTreeMap<String, std::result::Result<std::path::PathBuf, String>> {
    use crate::config::Origin;
    let mut out = BTreeMap::new();
    let dir = match &config.origin {
        Origin::Dir(d) => Some(d.clone()),
        Origin::Builtin => None,
    };
    let resolve = |rel: &str| -> std::result::Result<std::path::PathBuf, String> {
        match &dir {
            Some(d) => Ok(d.join(rel)),
            None => Err(format!("{rel} belongs to the built-in config; copy the config to a folder to edit it")),
        }
    };
    match &config.spec.aligner.proxies {
        Some(ProxiesSpec::Map(map)) => {
            for (name, source) in map {
                let e = match source {
                    ProxySource::File(f) => resolve(f),
                    ProxySource::Primitive(_) => Err("its proxy is a primitive, which cannot be edited (give it {file: GRID.json} in the config)".into()),
                };
                out.insert(name.clone(), e);
            }
        }
        Some(ProxiesSpec::Folder(folder)) => {
            for name in config.spec.valuations.keys() {
                out.insert(name.clone(), resolve(&format!("{folder}/{name}.json")));
            }
        }
        None => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Tensor};

    use super::*;
    use crate::valuation::{offset_grid, ArgValue, HandCrafted};

    /// Centres of typical second arguments (OCAtari 2.2.1 boxes, reference/atari-objects.md).
    fn references(predicate: &str) -> Vec<[f64; 2]> {
        match predicate {
            // Level-0 ladders (slots 14–16): x + w/2, y + h/2.
            "on_ladder" | "left_of_ladder" | "right_of_ladder" => vec![[136.0, 149.5], [24.0, 102.5], [136.0, 54.5]],
            // Monkeys and coconuts on the three lower floors.
            "close_by_monkey" => vec![[110.0, 164.5], [70.0, 116.5], [40.0, 68.5]],
            "close_by_throwncoconut" => vec![[100.0, 158.5], [60.0, 110.5]],
            // Divers in three lanes (y = 141 − 24k, h = 11).
            "left_of_diver" | "right_of_diver" | "higher_than_diver" | "deeper_than_diver" => {
                vec![[44.0, 146.5], [84.0, 98.5], [124.0, 74.5]]
            }
            "close_by_enemy" => vec![[40.0, 146.5], [90.0, 122.5], [130.0, 74.5]],
            "close_by_missile" => vec![[60.0, 151.0], [110.0, 103.0]],
            _ => vec![],
        }
    }

    /// IoU at 0.5 of a shipped primitive proxy of `predicate` and BlendRL's hand-crafted
    /// valuation of `handcrafted`, pooled over the reference objects, on the aligner's offset
    /// grid restricted to player positions inside the scene; and the recall, the share of the
    /// hand-crafted valuation's true points that the primitive covers.
    fn iou(config: &Config, predicate: &str, handcrafted: &str) -> (f64, f64) {
        let Some(ProxiesSpec::Map(map)) = &config.spec.aligner.proxies else { panic!("{}: no proxies map", config.file) };
        let Some(ProxySource::Primitive(prim)) = map.get(predicate) else { panic!("{predicate}: no primitive") };
        let [a, b] = argument_sizes(config, predicate).unwrap();
        let hand = HandCrafted::for_predicate(handcrafted).unwrap();
        let scene = config.spec.scene;
        let (mut inter, mut union, mut hand_true) = (0usize, 0usize, 0usize);
        for [ox, oy] in references(predicate) {
            let mut players = Vec::new();
            let mut objects = Vec::new();
            let mut prim_true = Vec::new();
            for [u, v] in offset_grid(config.spec.aligner.grid) {
                let (px, py) = (ox + u * scene.width, oy + v * scene.height);
                if !(0.0..=scene.width).contains(&px) || !(0.0..=scene.height).contains(&py) {
                    continue;
                }
                players.extend_from_slice(&[1.0f32, px as f32, py as f32, 0.0]);
                objects.extend_from_slice(&[1.0f32, ox as f32, oy as f32, 0.0]);
                prim_true.push(prim.value_normalised(u, v, &scene, a, b) > 0.5);
            }
            let n = prim_true.len();
            let t = |v: Vec<f32>| Tensor::from_vec(v, (1, n, 4), &Device::Cpu).unwrap().to_dtype(DType::F32).unwrap();
            let h = hand.eval(&[ArgValue::Objects(t(players)), ArgValue::Objects(t(objects))]).unwrap();
            let h = h.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            for (p, h) in prim_true.iter().zip(h) {
                let h = h > 0.5;
                inter += usize::from(*p && h);
                union += usize::from(*p || h);
                hand_true += usize::from(h);
            }
        }
        (inter as f64 / union.max(1) as f64, inter as f64 / hand_true.max(1) as f64)
    }

    #[test]
    fn both_yaml_forms_parse_and_round_trip() {
        let folder: ProxiesSpec = crate::config::parse_yaml("t.yaml", "proxies/claude").unwrap();
        assert_eq!(folder, ProxiesSpec::Folder("proxies/claude".into()));
        let text = "{on_ladder: {primitive: on}, close_by_monkey: {primitive: close_by, distance: 20, edge: 3}, left_of_ladder: {file: g.json}}";
        let map: ProxiesSpec = crate::config::parse_yaml("t.yaml", text).unwrap();
        let ProxiesSpec::Map(m) = &map else { panic!("{map:?}") };
        assert_eq!(m["on_ladder"], ProxySource::Primitive(PrimitiveProxy::new(Primitive::On)));
        assert_eq!(
            m["close_by_monkey"],
            ProxySource::Primitive(PrimitiveProxy { distance: Some(20.0), edge: Some(3.0), ..PrimitiveProxy::new(Primitive::CloseBy) })
        );
        assert_eq!(m["left_of_ladder"], ProxySource::File("g.json".into()));
        for spec in [folder, map] {
            let back: ProxiesSpec = crate::config::parse_yaml("t.yaml", &crate::config::to_yaml(&spec).unwrap()).unwrap();
            assert_eq!(back, spec);
        }
        for game in ["kangaroo", "seaquest"] {
            let config = Config::builtin(game).unwrap();
            let back: crate::config::GameConfig = crate::config::parse_yaml("t.yaml", &config.to_yaml().unwrap()).unwrap();
            assert_eq!(back, config.spec, "{game}: the saved config reads back");
        }
        let err = crate::config::parse_yaml::<ProxiesSpec>("t.yaml", "{on_ladder: {primitive: on, file: g.json}}").unwrap_err();
        assert!(err.to_string().contains("not both"), "{err}");
        let err = crate::config::parse_yaml::<ProxiesSpec>("t.yaml", "{on_ladder: {file: g.json, edge: 2}}").unwrap_err();
        assert!(err.to_string().contains("parameters of a primitive"), "{err}");
        let err = crate::config::parse_yaml::<ProxiesSpec>("t.yaml", "{on_ladder: {primitive: on, radius: 2}}").unwrap_err();
        assert!(err.to_string().contains("unknown field `radius`"), "{err}");
    }

    /// Every learned predicate of both shipped configs has a primitive proxy.
    #[test]
    fn shipped_configs_give_every_learned_predicate_a_primitive() {
        for game in ["kangaroo", "seaquest"] {
            let config = Config::builtin(game).unwrap();
            let Some(ProxiesSpec::Map(map)) = &config.spec.aligner.proxies else { panic!("{game}: no proxies map") };
            for (name, kind) in &config.spec.valuations {
                if *kind == crate::valuation::ValuationKind::Learned && declaration(&config, name).is_some() {
                    assert!(matches!(map.get(name), Some(ProxySource::Primitive(_))), "{game}: {name} has no primitive");
                    let grid = proxy_grid(&config, name, &map[name], config.spec.aligner.grid, &Device::Cpu).unwrap();
                    assert_eq!(grid.k(), 49);
                }
            }
        }
    }

    /// The shipped primitives agree with BlendRL's hand-crafted valuations of the same
    /// predicate (and, for directions, not with the opposite one: the signs match).
    #[test]
    fn shipped_primitives_agree_with_the_handcrafted_valuations() {
        // (game, predicate, IoU at least, recall at least, opposite predicate). Measured at
        // K = 49: Kangaroo on 0.23/0.83 (the boxes overlap for |Δx| < 8, BlendRL wants < 4),
        // left/right 0.59/0.78 and 0.57/0.74 (BlendRL's floor bands are not centred on the
        // ladder), close_by 0.65/1 and 0.81/1; Seaquest directions 0.91–0.92, close_by 0.93/1 (enemy)
        // and 1/1 (missile).
        let cases = [
            ("kangaroo", "on_ladder", 0.2, 0.8, None),
            ("kangaroo", "left_of_ladder", 0.5, 0.7, Some("right_of_ladder")),
            ("kangaroo", "right_of_ladder", 0.5, 0.7, Some("left_of_ladder")),
            ("kangaroo", "close_by_monkey", 0.6, 0.95, None),
            ("kangaroo", "close_by_throwncoconut", 0.75, 0.95, None),
            ("seaquest", "left_of_diver", 0.85, 0.85, Some("right_of_diver")),
            ("seaquest", "right_of_diver", 0.85, 0.85, Some("left_of_diver")),
            ("seaquest", "higher_than_diver", 0.85, 0.85, Some("deeper_than_diver")),
            ("seaquest", "deeper_than_diver", 0.85, 0.85, Some("higher_than_diver")),
            ("seaquest", "close_by_enemy", 0.85, 0.95, None),
            ("seaquest", "close_by_missile", 0.9, 0.95, None),
        ];
        let mut failures = Vec::new();
        for (game, predicate, at_least, recall_at_least, opposite) in cases {
            let config = Config::builtin(game).unwrap();
            let (same, recall) = iou(&config, predicate, predicate);
            if same < at_least || recall < recall_at_least {
                failures.push(format!(
                    "{game} {predicate}: IoU {same:.3} (at least {at_least}), recall {recall:.3} (at least {recall_at_least})"
                ));
            }
            if let Some(opposite) = opposite {
                let (other, _) = iou(&config, predicate, opposite);
                if other >= 0.05 {
                    failures.push(format!("{game} {predicate}: IoU {other:.3} with {opposite} (wrong sign?)"));
                }
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }
}
