//! What a scenario declares its results must show: `[[expect]]` tables, each a condition on
//! one metric of one run (`min`, `max`, or `is` for a flag) or `any` of several, evaluated in
//! Rust ([`Scenario::check`]) so that `griprace scenario run --check` means the same for every
//! file.
//!
//! ```toml
//! [[expect]]
//! run = "uniform"
//! why = "without the GripMap the ego spins or overuses the grip by 30 %"
//! any = [{ metric = "spun", is = true }, { metric = "peak_true_utilisation", min = 1.3 }]
//! [[expect]]
//! run = "gripmap"
//! metric = "peak_true_utilisation"
//! max = 1.0
//! ```

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};

use super::metrics::{METRICS, RunResult};
use super::spec::Scenario;

/// A condition on one metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// The metric ([`METRICS`]).
    pub metric: String,
    /// Lower bound (inclusive) of a numeric metric.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Upper bound (inclusive) of a numeric metric.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// The value of a flag (`spun`, `passed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is: Option<bool>,
    /// Bound the ratio of the metric to the same metric of this run instead of the metric
    /// itself (e.g. a lap time against the no-GripMap run's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_to: Option<String>,
    /// Bound the difference of the metric minus the same metric of this run (e.g. an entry
    /// speed against the no-GripMap run's: `diff_to = "uniform"`, `max = -3`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diff_to: Option<String>,
}

/// One `[[expect]]` table: a run and either one condition (`metric`, …) or `any` of several.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectDef {
    /// The run whose result is checked.
    pub run: String,
    /// What it shows (printed with a failure).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub why: String,
    /// The metric of a single condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metric: Option<String>,
    /// Lower bound of a single condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Upper bound of a single condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Flag value of a single condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is: Option<bool>,
    /// Ratio to another run's value, for a single condition ([`Condition::ratio_to`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_to: Option<String>,
    /// Difference to another run's value, for a single condition ([`Condition::diff_to`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diff_to: Option<String>,
    /// Alternatives: the expectation holds if any holds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub any: Vec<Condition>,
}

impl Condition {
    fn validate(&self, what: &str) -> Result<()> {
        if !METRICS.contains(&self.metric.as_str()) {
            return Err(Error::invalid(format!(
                "{what}.metric = {:?}: no such metric (metrics: {METRICS:?})",
                self.metric
            )));
        }
        let bounds = self.min.is_some() || self.max.is_some();
        let relative = self.ratio_to.is_some() || self.diff_to.is_some();
        if bounds == self.is.is_some() || (relative && !bounds) {
            return Err(Error::invalid(format!(
                "{what}: give `min` and/or `max` (a number) or `is` (a flag), not both or neither"
            )));
        }
        if self.ratio_to.is_some() && self.diff_to.is_some() {
            return Err(Error::invalid(format!(
                "{what}: give `ratio_to` or `diff_to`, not both"
            )));
        }
        for (k, v) in [("min", self.min), ("max", self.max)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(Error::invalid(format!("{what}.{k} = {v} must be finite")));
            }
        }
        Ok(())
    }

    /// The other run of a relative condition (`ratio_to` or `diff_to`).
    pub fn other_run(&self) -> Option<&String> {
        self.ratio_to.as_ref().or(self.diff_to.as_ref())
    }

    /// `None` when it holds, else what the result showed (`other`: the `ratio_to` or
    /// `diff_to` run's result).
    fn failure(&self, r: &serde_json::Value, other: Option<&serde_json::Value>) -> Option<String> {
        if let Some(name) = self.other_run() {
            let ratio = self.ratio_to.is_some();
            let a = r.get(&self.metric).and_then(|x| x.as_f64());
            let b = other
                .and_then(|o| o.get(&self.metric))
                .and_then(|x| x.as_f64());
            let (op, word) = if ratio {
                ("/", "ratio")
            } else {
                ("−", "difference")
            };
            return match (a, b) {
                (Some(a), Some(b)) if !ratio || b != 0.0 => {
                    let q = if ratio { a / b } else { a - b };
                    let holds = self.min.is_none_or(|m| q >= m) && self.max.is_none_or(|m| q <= m);
                    (!holds).then(|| {
                        format!(
                            "{} {op} {name}'s = {q:.4} (expected {})",
                            self.metric,
                            self.describe()
                        )
                    })
                }
                _ => Some(format!(
                    "{} has no {word} to {name}'s ({a:?} {op} {b:?})",
                    self.metric
                )),
            };
        }
        let v = r.get(&self.metric);
        let shown = match v {
            None | Some(serde_json::Value::Null) => "none".to_string(),
            Some(x) => x.to_string(),
        };
        let holds = match (
            self.is,
            v.and_then(|x| x.as_f64()),
            v.and_then(|x| x.as_bool()),
        ) {
            (Some(want), _, Some(b)) => b == want,
            (None, Some(x), _) => {
                self.min.is_none_or(|m| x >= m) && self.max.is_none_or(|m| x <= m)
            }
            _ => false,
        };
        (!holds).then(|| format!("{} = {shown} (expected {})", self.metric, self.describe()))
    }

    fn describe(&self) -> String {
        match (self.is, self.min, self.max) {
            (Some(b), _, _) => format!("{b}"),
            (None, Some(a), Some(b)) => format!("in [{a}, {b}]"),
            (None, Some(a), None) => format!("≥ {a}"),
            (None, None, Some(b)) => format!("≤ {b}"),
            _ => "a value".into(),
        }
    }
}

impl ExpectDef {
    /// The conditions (the single one or the `any` list).
    pub fn conditions(&self) -> Vec<Condition> {
        match &self.metric {
            Some(m) => vec![Condition {
                metric: m.clone(),
                min: self.min,
                max: self.max,
                is: self.is,
                ratio_to: self.ratio_to.clone(),
                diff_to: self.diff_to.clone(),
            }],
            None => self.any.clone(),
        }
    }

    /// Checks the table against the scenario (`k`: its index, for messages).
    pub(crate) fn validate(&self, sc: &Scenario, k: usize) -> Result<()> {
        let what = format!("expect[{k}]");
        sc.run_def(&self.run)
            .map_err(|e| e.context(format!("{what}.run")))?;
        let single = self.metric.is_some();
        let parts = self.min.is_some()
            || self.max.is_some()
            || self.is.is_some()
            || self.ratio_to.is_some()
            || self.diff_to.is_some();
        let alternatives = !self.any.is_empty();
        if single == alternatives || (alternatives && parts) {
            return Err(Error::invalid(format!(
                "{what}: give either `metric` (with `min`/`max`/`is`) or `any` (a list of such conditions)"
            )));
        }
        for (j, c) in self.conditions().iter().enumerate() {
            let w = if single {
                what.clone()
            } else {
                format!("{what}.any[{j}]")
            };
            c.validate(&w)?;
            for (key, r) in [("ratio_to", &c.ratio_to), ("diff_to", &c.diff_to)] {
                if let Some(r) = r {
                    sc.run_def(r).map_err(|e| e.context(format!("{w}.{key}")))?;
                }
            }
        }
        Ok(())
    }
}

/// The metrics of `r` as JSON (no logs).
fn metrics_of(r: &RunResult) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(r)
        .map_err(|err| Error::invalid(format!("expect: result of {:?}: {err}", r.belief)))?;
    if let Some(m) = v.as_object_mut() {
        m.remove("cars");
    }
    Ok(v)
}

/// The verdict on one expectation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The run.
    pub run: String,
    /// What the expectation shows.
    pub why: String,
    /// Whether it holds (false also when the run was not in the results).
    pub holds: bool,
    /// What the result showed, for a failure.
    pub detail: String,
}

/// Evaluated expectations.
pub type Expectation = Vec<Outcome>;

impl Scenario {
    /// Evaluates every `[[expect]]` table on `results` (the runs' results in any order; an
    /// expectation whose run is missing fails).
    pub fn check(&self, results: &[RunResult]) -> Result<Expectation> {
        let mut out = Vec::with_capacity(self.expect.len());
        for e in &self.expect {
            let why = e.why.clone();
            let Some(r) = results.iter().find(|r| r.belief == e.run) else {
                out.push(Outcome {
                    run: e.run.clone(),
                    why,
                    holds: false,
                    detail: format!("run {:?} is not in the results", e.run),
                });
                continue;
            };
            let v = metrics_of(r)?;
            let mut fails = Vec::new();
            for c in e.conditions() {
                let other = match c.other_run() {
                    Some(n) => match results.iter().find(|r| &r.belief == n) {
                        Some(o) => Some(metrics_of(o)?),
                        None => None,
                    },
                    None => None,
                };
                fails.extend(c.failure(&v, other.as_ref()));
            }
            let holds = fails.len() < e.conditions().len();
            out.push(Outcome {
                run: e.run.clone(),
                why,
                holds,
                detail: if holds {
                    String::new()
                } else {
                    fails.join(" and ")
                },
            });
        }
        Ok(out)
    }
}
