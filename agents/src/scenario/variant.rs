//! Scenario variants: `[variant.NAME]` overlays of a file, merged key by key (arrays of named
//! tables entry by entry).

use std::collections::BTreeMap;

use griprace_env_core::error::{Error, Result};

use super::spec::Scenario;

impl Scenario {
    /// The variant `name` of this scenario: its `[variant.NAME]` overlay merged into the file
    /// (see [`Scenario::variants`]), then validated. A variant's `description`, if any,
    /// replaces the scenario's; it cannot change `name`, `version` or define variants.
    pub fn variant(&self, name: &str) -> Result<Scenario> {
        let overlay = self.variants.get(name).ok_or_else(|| {
            Error::invalid(format!(
                "scenario {:?} has no variant {name:?} (variants: {:?})",
                self.name,
                self.variants.keys().collect::<Vec<_>>()
            ))
        })?;
        let what = format!("scenario {:?}, variant {name:?}", self.name);
        for key in ["name", "version", "variant"] {
            if overlay.contains_key(key) {
                return Err(Error::invalid(format!(
                    "{what}: a variant cannot set {key:?}"
                )));
            }
        }
        let mut base = Scenario {
            variants: BTreeMap::new(),
            selected_variant: None,
            ..self.clone()
        };
        // The merged file: the scenario as parsed (defaults filled in), the overlay on top.
        let mut doc =
            toml::Table::try_from(&base).map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        merge(&mut doc, overlay);
        base = toml::Value::Table(doc)
            .try_into()
            .map_err(|e| Error::invalid(format!("{what}: {e}")))?;
        base.validate().map_err(|e| e.context(&what))?;
        base.variants = self.variants.clone();
        base.selected_variant = Some(name.to_string());
        Ok(base)
    }
}

/// Merges `overlay` into `doc` (see [`Scenario::variants`]).
pub(crate) fn merge(doc: &mut toml::Table, overlay: &toml::Table) {
    for (k, v) in overlay {
        match (doc.get_mut(k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(o)) => merge(d, o),
            (Some(toml::Value::Array(d)), toml::Value::Array(o))
                if named_tables(d) && named_tables(o) =>
            {
                for entry in o {
                    let name = entry.get("name");
                    match d.iter_mut().find(|e| e.get("name") == name) {
                        Some(toml::Value::Table(t)) => {
                            if let toml::Value::Table(e) = entry {
                                merge(t, e)
                            }
                        }
                        _ => d.push(entry.clone()),
                    }
                }
            }
            _ => {
                doc.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Whether every entry of `a` is a table with a string `name` (and there is one).
fn named_tables(a: &[toml::Value]) -> bool {
    !a.is_empty()
        && a.iter()
            .all(|e| matches!(e.get("name"), Some(toml::Value::String(_))))
}
