//! Benchmark suites: versioned sets of overtaking situations, each a scenario with seeded
//! variations, on which any ego driver is measured episode by episode ([`episode`]) and
//! summarised with bootstrap confidence intervals ([`stats`]).
//!
//! A suite file (`tracks/suites/*.toml`, shipped ones embedded) names its situations:
//!
//! ```toml
//! name = "overtake"            # the suite's id is "overtake-v0": name and version
//! version = 0                  # bumped whenever a situation changes
//! format = 1                   # the file format (SUITE_FORMAT)
//! seeds = 8                    # episodes per situation by default
//! [[situation]]
//! name = "oval-dusty-outside"
//! scenario = "lvms-outside-pass"   # a shipped scenario, or a file relative to the suite
//! variant = "tum"                  # optional: one of its [variant.NAME] overlays
//! belief = { estimate = { std = 0.03, bias = -0.02 } }  # the ego's GripMap belief
//! set = { duration = 8.0 }         # fixed changes (merged as a variant overlay)
//! replace = { truth = { kind = "uniform", theta = 0.9 } }  # fixed values, replaced whole
//! [[situation.vary]]               # one draw per episode, in order, from its seed
//! path = "car.defender.planner.v_max"   # car tables by name
//! uniform = [66.0, 72.0]           # or int = [lo, hi], choose = [values], pick = [tables]
//! ```
//!
//! An episode is (situation, index): its seed is a hash of the suite id, the situation and the
//! index, the variations are drawn from it, the scenario's runs are replaced by one run
//! (`"episode"`) in which the ego has the belief its driver is given, and its `[[expect]]`
//! tables are dropped. The same suite, situation and index give the same scenario, bit for bit,
//! wherever and in whatever order episodes run.

pub mod episode;
pub mod stats;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};

use crate::scenario::spec::toml_error;
use crate::scenario::variant::merge;
use crate::scenario::{self, BeliefDef, Scenario, ScenarioKind};

pub use episode::{
    BASELINES, EgoBelief, EpisodeResult, PlannerSpec, PreparedEpisode, SoloRef, Trace, score_of,
};
pub use stats::{Aggregate, Comparison, Interval, SituationStats, aggregate, compare};

/// The suite file format this build reads.
pub const SUITE_FORMAT: u32 = 1;

/// The name of the one run of an episode's scenario.
pub const EPISODE_RUN: &str = "episode";

/// The shipped suites (`tracks/suites/*.toml`), embedded: (id, TOML text).
pub const BUILTIN_SUITES: [(&str, &str); 1] = [(
    "overtake-v0",
    include_str!("../../../tracks/suites/overtake-v0.toml"),
)];

fn eight() -> usize {
    8
}

/// A benchmark suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// Its name (the id is `NAME-vVERSION`).
    pub name: String,
    /// Its version: bumped whenever a situation changes, carried by every result.
    pub version: u32,
    /// The file format ([`SUITE_FORMAT`]).
    pub format: u32,
    /// What it measures.
    #[serde(default)]
    pub description: String,
    /// Episodes per situation unless a situation or the caller says otherwise (8).
    #[serde(default = "eight")]
    pub seeds: usize,
    /// The fingerprint of its episodes' scenarios ([`Suite::compute_fingerprint`]): a test
    /// checks the shipped suites against it, so that a changed situation (or a changed scenario
    /// or default it uses) cannot go without a new version.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
    /// The situations, in order.
    #[serde(rename = "situation")]
    pub situations: Vec<Situation>,
    /// Where relative scenario paths point (the suite file's directory).
    #[serde(skip)]
    pub base: Option<PathBuf>,
}

/// One situation of a suite: a scenario, fixed changes and seeded variations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Situation {
    /// Its name (unique in the suite).
    pub name: String,
    /// What happens in it.
    #[serde(default)]
    pub description: String,
    /// A shipped scenario's name, or a scenario file (relative to the suite file).
    pub scenario: String,
    /// One of the scenario's variants (none: the file as written).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// The ego's GripMap belief: what a driver is given as "the map" (`setup(ctx)`) and what
    /// the built-in `gripmap` baseline plans on; never the truth itself.
    pub belief: BeliefDef,
    /// Fixed changes to the scenario, merged as a variant overlay.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub set: toml::Table,
    /// Fixed replacements, by dotted path (as [`Vary::path`]): the value replaces what is
    /// there whole (e.g. `"truth"`: another kind of map), after `set`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub replace: BTreeMap<String, toml::Value>,
    /// The variations, drawn in order from the episode's seed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vary: Vec<Vary>,
    /// Episodes of this situation by default (none: the suite's `seeds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<usize>,
}

/// One variation of a situation: a value drawn for `path`, or an overlay picked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// The key it sets, dotted (`car.NAME.…` addresses a car by name; also `run`, zones by
    /// index are not addressable): e.g. `"car.defender.start.s"`, `"truth.seed"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// A float, uniform in `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform: Option<(f64, f64)>,
    /// An integer, uniform in `[lo, hi]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub int: Option<(i64, i64)>,
    /// One of these values, equally likely.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choose: Option<Vec<toml::Value>>,
    /// One of these overlays (merged at the top like a variant), equally likely; no `path`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pick: Option<Vec<toml::Table>>,
    /// Its name in the results (default: the path, or `"pick"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

impl Vary {
    /// Its name in the results.
    pub fn label(&self) -> String {
        self.name
            .clone()
            .or_else(|| self.path.clone())
            .unwrap_or_else(|| "pick".into())
    }

    fn validate(&self, what: &str) -> Result<()> {
        let kinds = [
            self.uniform.is_some(),
            self.int.is_some(),
            self.choose.is_some(),
            self.pick.is_some(),
        ];
        if kinds.iter().filter(|&&k| k).count() != 1 {
            return Err(Error::invalid(format!(
                "{what}: give exactly one of uniform, int, choose or pick"
            )));
        }
        if self.pick.is_some() == self.path.is_some() {
            return Err(Error::invalid(format!(
                "{what}: uniform, int and choose need a path; pick takes none (its tables are overlays)"
            )));
        }
        if let Some(p) = &self.path
            && (p.is_empty() || p.split('.').any(str::is_empty))
        {
            return Err(Error::invalid(format!(
                "{what}.path = {p:?}: expected dotted keys such as \"car.defender.start.s\""
            )));
        }
        if let Some((lo, hi)) = self.uniform
            && !(lo.is_finite() && hi.is_finite() && lo <= hi)
        {
            return Err(Error::invalid(format!(
                "{what}.uniform = [{lo}, {hi}]: expected finite lo ≤ hi"
            )));
        }
        if let Some((lo, hi)) = self.int
            && lo > hi
        {
            return Err(Error::invalid(format!(
                "{what}.int = [{lo}, {hi}]: expected lo ≤ hi"
            )));
        }
        if self.choose.as_ref().is_some_and(Vec::is_empty)
            || self.pick.as_ref().is_some_and(Vec::is_empty)
        {
            return Err(Error::invalid(format!(
                "{what}: choose and pick need at least one entry"
            )));
        }
        Ok(())
    }

    /// Draws this variation into `doc`; returns the value drawn (a pick: its index).
    fn apply(&self, doc: &mut toml::Table, rng: &mut ChaCha8Rng) -> Result<toml::Value> {
        let value = if let Some((lo, hi)) = self.uniform {
            let u: f64 = rng.random();
            toml::Value::Float(lo + (hi - lo) * u)
        } else if let Some((lo, hi)) = self.int {
            toml::Value::Integer(rng.random_range(lo..=hi))
        } else if let Some(c) = &self.choose {
            c[rng.random_range(0..c.len())].clone()
        } else {
            let p = self.pick.as_ref().expect("validated: one kind");
            let k = rng.random_range(0..p.len());
            merge(doc, &p[k]);
            return Ok(toml::Value::Integer(k as i64));
        };
        let path = self.path.as_deref().expect("validated: a path");
        set_path(doc, path, value.clone())?;
        Ok(value)
    }
}

/// Sets the dotted `path` of `doc` to `value`: tables are walked (and created), an array of
/// named tables (`car`, `run`) takes the next key as an entry's name.
pub fn set_path(doc: &mut toml::Table, path: &str, value: toml::Value) -> Result<()> {
    let keys: Vec<&str> = path.split('.').collect();
    let mut table = doc;
    let mut k = 0;
    while k + 1 < keys.len() {
        let key = keys[k];
        let entry = table
            .entry(key)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            toml::Value::Array(a) => {
                let name = keys[k + 1];
                k += 1;
                let found = a.iter_mut().find_map(|e| match e {
                    toml::Value::Table(t)
                        if t.get("name").and_then(toml::Value::as_str) == Some(name) =>
                    {
                        Some(t)
                    }
                    _ => None,
                });
                match found {
                    Some(t) if k + 1 < keys.len() => t,
                    Some(_) => {
                        return Err(Error::invalid(format!(
                            "path {path:?}: {key}.{name} is a table, give a key inside it"
                        )));
                    }
                    None => {
                        return Err(Error::invalid(format!(
                            "path {path:?}: no {key} entry is named {name:?}"
                        )));
                    }
                }
            }
            other => {
                return Err(Error::invalid(format!(
                    "path {path:?}: {key} is a {}, not a table",
                    other.type_str()
                )));
            }
        };
        k += 1;
    }
    table.insert(keys[keys.len() - 1].to_string(), value);
    Ok(())
}

/// One episode of a suite: a situation and the index of its seed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Episode {
    /// The situation's name.
    pub situation: String,
    /// The episode's index within the situation (0, 1, …).
    pub index: usize,
    /// Its seed (from the suite id, the situation and the index).
    pub seed: u64,
}

impl Episode {
    /// `situation/index`.
    pub fn id(&self) -> String {
        format!("{}/{}", self.situation, self.index)
    }
}

/// FNV-1a 64 of `text`, continuing from `h`.
fn fnv1a(mut h: u64, text: &str) -> u64 {
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a's offset basis.
const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of `text`, then splitmix64 with `index`: a seed that depends only on them.
fn episode_seed(text: &str, index: usize) -> u64 {
    let h = fnv1a(FNV_BASIS, text);
    let mut z = h ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Suite {
    /// Parses a suite file's text; `origin` names it in errors (line and key), `base` is where
    /// its relative scenario paths point. Checks the structure ([`Suite::validate`]).
    pub fn from_toml(text: &str, origin: &str, base: Option<PathBuf>) -> Result<Suite> {
        let mut s: Suite =
            toml::from_str(text).map_err(|e| toml_error("suite", text, origin, &e))?;
        s.base = base;
        s.validate()
            .map_err(|e| e.into_config().context(format!("suite {origin}")))?;
        Ok(s)
    }

    /// Reads a suite file.
    pub fn load(path: &Path) -> Result<Suite> {
        let text = griprace_env_core::error::read_to_string(path)?;
        Suite::from_toml(
            &text,
            &path.display().to_string(),
            path.parent().map(Path::to_path_buf),
        )
    }

    /// Its id, `NAME-vVERSION`.
    pub fn id(&self) -> String {
        format!("{}-v{}", self.name, self.version)
    }

    /// Checks names, counts and variations (not the scenarios: [`Suite::check`]).
    pub fn validate(&self) -> Result<()> {
        if self.format != SUITE_FORMAT {
            return Err(Error::invalid(format!(
                "format = {}: this build reads suite format {SUITE_FORMAT}",
                self.format
            )));
        }
        if self.name.is_empty() || self.name.contains(char::is_whitespace) {
            return Err(Error::invalid(format!(
                "name = {:?}: expected a non-empty name without spaces",
                self.name
            )));
        }
        if !(1..=10_000).contains(&self.seeds) {
            return Err(Error::invalid(format!(
                "seeds = {} must lie in [1, 10000]",
                self.seeds
            )));
        }
        if self.situations.is_empty() {
            return Err(Error::invalid("a suite needs at least one [[situation]]"));
        }
        for (k, s) in self.situations.iter().enumerate() {
            let what = format!("situation[{k}] ({:?})", s.name);
            if s.name.is_empty() || s.name.contains(['/', ' ']) {
                return Err(Error::invalid(format!(
                    "{what}.name: expected a non-empty name without '/' or spaces"
                )));
            }
            if self.situations[..k].iter().any(|o| o.name == s.name) {
                return Err(Error::invalid(format!("{what}: the name is used twice")));
            }
            if let Some(n) = s.seeds
                && !(1..=10_000).contains(&n)
            {
                return Err(Error::invalid(format!(
                    "{what}.seeds = {n} must lie in [1, 10000]"
                )));
            }
            if matches!(&s.belief, BeliefDef::Named(n) if n == "truth") {
                return Err(Error::invalid(format!(
                    "{what}.belief = \"truth\": a driver is never given the ground truth (the `truth` baseline plans on it; give an estimate or a map)"
                )));
            }
            for key in ["name", "version", "variant", "run", "expect"] {
                if s.set.contains_key(key) {
                    return Err(Error::invalid(format!(
                        "{what}.set cannot set {key:?} (an episode has one run of its own)"
                    )));
                }
            }
            for (j, v) in s.vary.iter().enumerate() {
                v.validate(&format!("{what}.vary[{j}]"))?;
            }
        }
        Ok(())
    }

    /// The situation named `name`.
    pub fn situation(&self, name: &str) -> Result<&Situation> {
        self.situations
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "suite {} has no situation {name:?} (situations: {:?})",
                    self.id(),
                    self.situations.iter().map(|s| &s.name).collect::<Vec<_>>()
                ))
                .into_config()
            })
    }

    /// The episodes, situation by situation: `seeds` per situation (none: each situation's
    /// own count, else the suite's), of the situations named in `only` (none: all).
    pub fn episodes(&self, seeds: Option<usize>, only: Option<&[String]>) -> Result<Vec<Episode>> {
        if let Some(o) = only {
            for n in o {
                self.situation(n)?;
            }
        }
        if let Some(n) = seeds
            && !(1..=10_000).contains(&n)
        {
            return Err(Error::invalid(format!(
                "seeds = {n} must lie in [1, 10000]"
            )));
        }
        let id = self.id();
        let mut out = Vec::new();
        for s in &self.situations {
            if only.is_some_and(|o| !o.contains(&s.name)) {
                continue;
            }
            let n = seeds.or(s.seeds).unwrap_or(self.seeds);
            for index in 0..n {
                out.push(Episode {
                    situation: s.name.clone(),
                    index,
                    seed: episode_seed(&format!("{id}/{}", s.name), index),
                });
            }
        }
        Ok(out)
    }

    /// Episode `index` of situation `situation` (any index: a suite runs 0..seeds).
    pub fn episode(&self, situation: &str, index: usize) -> Result<Episode> {
        self.situation(situation)?;
        Ok(Episode {
            situation: situation.to_string(),
            index,
            seed: episode_seed(&format!("{}/{situation}", self.id()), index),
        })
    }

    /// The scenario a situation starts from (shipped, or a file next to the suite; its
    /// variant applied).
    pub fn base_scenario(&self, s: &Situation) -> Result<Scenario> {
        let sc = match self.scenario_file(s) {
            Some(p) => Scenario::load(&p)?,
            None => scenario::builtin(&s.scenario)?,
        };
        match &s.variant {
            Some(v) => sc.variant(v),
            None => Ok(sc),
        }
    }

    /// The directory relative track paths of situation `s`'s scenario point to.
    pub fn scenario_dir(&self, s: &Situation) -> Option<PathBuf> {
        self.scenario_file(s)
            .and_then(|p| p.parent().map(Path::to_path_buf))
    }

    /// Situation `s`'s scenario file (relative paths: next to the suite file); none for a
    /// shipped scenario's name.
    fn scenario_file(&self, s: &Situation) -> Option<PathBuf> {
        if !s.scenario.ends_with(".toml") {
            return None;
        }
        let p = Path::new(&s.scenario);
        Some(match &self.base {
            Some(b) if p.is_relative() => b.join(p),
            _ => p.to_path_buf(),
        })
    }

    /// The scenario of episode `ep` with the ego believing `belief` and its planner options
    /// overlaid by `planner`, and the values drawn (by variation name, in order).
    pub fn episode_scenario(
        &self,
        ep: &Episode,
        belief: &BeliefDef,
        planner: &toml::Table,
    ) -> Result<(Scenario, Vec<(String, toml::Value)>)> {
        let s = self.situation(&ep.situation)?;
        let what = format!("suite {} situation {:?}", self.id(), s.name);
        let base = self.base_scenario(s).map_err(|e| e.context(&what))?;
        if base.kind() != ScenarioKind::Race {
            return Err(Error::invalid(format!(
                "{what}: scenario {:?} is not a race (a raceline, planner-bench or learning scenario cannot be an episode)",
                base.name
            )));
        }
        let ego = base
            .ego_def()
            .map(|c| c.name.clone())
            .ok_or_else(|| Error::invalid(format!("{what}: the scenario has no ego")))?;
        let clean = Scenario {
            variants: BTreeMap::new(),
            selected_variant: None,
            expect: Vec::new(),
            ..base
        };
        let mut doc =
            toml::Table::try_from(&clean).map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        merge(&mut doc, &s.set);
        for (path, value) in &s.replace {
            set_path(&mut doc, path, value.clone())
                .map_err(|e| e.context(format!("{what}.replace")))?;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(ep.seed);
        let mut drawn = Vec::with_capacity(s.vary.len());
        for (j, v) in s.vary.iter().enumerate() {
            let value = v
                .apply(&mut doc, &mut rng)
                .map_err(|e| e.context(format!("{what}.vary[{j}]")))?;
            drawn.push((v.label(), value));
        }
        // The world's seed too (its own noise, if any).
        doc.insert("seed".into(), toml::Value::Integer((ep.seed >> 1) as i64));
        let mut beliefs = toml::Table::new();
        beliefs.insert(
            ego.clone(),
            toml::Value::try_from(belief).map_err(|e| Error::invalid(format!("{what}: {e}")))?,
        );
        let mut run = toml::Table::new();
        run.insert("name".into(), EPISODE_RUN.into());
        run.insert("beliefs".into(), toml::Value::Table(beliefs));
        doc.insert(
            "run".into(),
            toml::Value::Array(vec![toml::Value::Table(run)]),
        );
        if !planner.is_empty() {
            let mut ego_over = toml::Table::new();
            ego_over.insert("name".into(), ego.clone().into());
            ego_over.insert("planner".into(), toml::Value::Table(planner.clone()));
            let mut over = toml::Table::new();
            over.insert(
                "car".into(),
                toml::Value::Array(vec![toml::Value::Table(ego_over)]),
            );
            merge(&mut doc, &over);
        }
        let sc: Scenario = toml::Value::Table(doc)
            .try_into()
            .map_err(|e| Error::invalid(format!("{what}, episode {}: {e}", ep.index)))?;
        sc.validate()
            .map_err(|e| e.context(format!("{what}, episode {}", ep.index)))?;
        Ok((sc, drawn))
    }

    /// The fingerprint of the suite: FNV-1a over the JSON of the first two episodes' scenarios
    /// of every situation (defaults filled in: a changed planner default changes it too) and
    /// the situations' definitions, as 16 hex digits.
    pub fn compute_fingerprint(&self) -> Result<String> {
        let mut h = fnv1a(FNV_BASIS, &self.id());
        for s in &self.situations {
            let def = serde_json::to_string(s).map_err(|e| Error::invalid(e.to_string()))?;
            h = fnv1a(h, &def);
            for index in 0..2 {
                let ep = self.episode(&s.name, index)?;
                let (sc, _) = self.episode_scenario(&ep, &s.belief, &toml::Table::new())?;
                let text = serde_json::to_string(&sc).map_err(|e| Error::invalid(e.to_string()))?;
                h = fnv1a(h, &text);
            }
        }
        Ok(format!("{h:016x}"))
    }

    /// Builds every situation's first episode's scenario (no track is loaded): a bad
    /// scenario name, variant, path or value fails here, naming the situation.
    pub fn check(&self) -> Result<()> {
        for ep in self.episodes(Some(1), None)? {
            let s = self.situation(&ep.situation)?;
            self.episode_scenario(&ep, &s.belief, &toml::Table::new())
                .map_err(Error::into_config)?;
        }
        Ok(())
    }
}

/// The ids of the shipped suites.
pub fn builtin_suite_names() -> Vec<&'static str> {
    BUILTIN_SUITES.iter().map(|(n, _)| *n).collect()
}

/// The shipped suite `id` (e.g. `"overtake-v0"`), parsed.
pub fn builtin_suite(id: &str) -> Result<Suite> {
    let (_, text) = BUILTIN_SUITES
        .iter()
        .find(|(n, _)| *n == id)
        .ok_or_else(|| {
            Error::invalid(format!(
                "no shipped suite {id:?} (shipped: {:?}; or give a suite file)",
                builtin_suite_names()
            ))
        })?;
    Suite::from_toml(text, &format!("{id} (shipped)"), None)
}
