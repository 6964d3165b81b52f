//! The dissertation's reported numbers and statements (`data/dissertation.toml`, compiled in),
//! for every place that sets them beside the simulation's.

use crate::CliError;

const DATA: &str = include_str!("../../../data/dissertation.toml");

/// The dissertation's data file.
pub struct Data(toml::Value);

impl Data {
    pub fn load() -> Result<Self, CliError> {
        DATA.parse::<toml::Value>()
            .map(Data)
            .map_err(|e| CliError { code: 1, message: format!("data/dissertation.toml: {e}") })
    }
    pub fn str(&self, table: &str, key: &str) -> String {
        self.0.get(table).and_then(|t| t.get(key)).and_then(|v| v.as_str()).unwrap_or("").to_string()
    }
    pub fn nums(&self, table: &str, key: &str) -> Vec<f64> {
        self.0
            .get(table)
            .and_then(|t| t.get(key))
            .and_then(|v| v.as_array())
            .map(|a| a.iter().filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64))).collect())
            .unwrap_or_default()
    }
    pub fn rows(&self, table: &str, key: &str) -> Vec<Vec<f64>> {
        self.0
            .get(table)
            .and_then(|t| t.get(key))
            .and_then(|v| v.as_array())
            .map(|a| {
                a.iter()
                    .map(|r| {
                        r.as_array()
                            .map(|r| r.iter().filter_map(|x| x.as_float()).collect())
                            .unwrap_or_default()
                    })
                    .collect()
            })
            .unwrap_or_default()
    }
    pub fn bools(&self, table: &str, key: &str) -> Vec<bool> {
        self.0
            .get(table)
            .and_then(|t| t.get(key))
            .and_then(|v| v.as_array())
            .map(|a| a.iter().filter_map(|x| x.as_bool()).collect())
            .unwrap_or_default()
    }
    pub fn reason(&self, key: &str) -> String {
        self.str("reasons", key)
    }
}
