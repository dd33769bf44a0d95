//! The certified branches of a spec (`design --branches`): JSON and table.

use std::fmt::Write;

use serde::Serialize;

use super::DesignJson;
use crate::branches::Branch;

/// One entry of `design --branches --format json`: the design object plus
/// the figures a user picks a branch by.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct BranchJson {
    /// The design object, as [`super::json`] writes it.
    #[serde(flatten)]
    pub design: DesignJson,
    /// The smallest impulse amplitude.
    pub min_amplitude: f64,
    /// The certificate's worst margin (null without a limit).
    pub worst_margin: Option<f64>,
    /// I(limit) of the reference curve.
    pub insensitivity: f64,
}

/// `{"branches": [...]}`: every certified branch, shortest first.
pub(crate) fn branches_json(branches: &[Branch]) -> String {
    #[derive(Serialize)]
    struct All {
        branches: Vec<BranchJson>,
    }
    let all = All {
        branches: branches
            .iter()
            .map(|b| BranchJson {
                design: DesignJson::from(&b.design),
                min_amplitude: b.min_amplitude,
                worst_margin: b.worst_margin,
                insensitivity: b.insensitivity,
            })
            .collect(),
    };
    serde_json::to_string_pretty(&all).unwrap_or_default() + "\n"
}

/// The branches as a table: one row each, shortest first, numbered for
/// `--branch K`.
pub(crate) fn branches_table(branches: &[Branch]) -> String {
    let mut out = String::new();
    if let Some(first) = branches.first() {
        let _ = writeln!(
            out,
            "{}  ({} Hz, damping {}): {} certified branch(es)",
            first.design.name,
            first.design.frequency,
            first.design.damping,
            branches.len()
        );
    }
    let _ = writeln!(
        out,
        "{:>3}  {:>12}  {:>14}  {:>8}  {:>14}  {:>12}  {:>12}",
        "K",
        "duration [T]",
        "duration [s]",
        "impulses",
        "min amplitude",
        "worst margin",
        "I(limit)"
    );
    for (k, b) in branches.iter().enumerate() {
        let margin = b
            .worst_margin
            .map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"));
        let _ = writeln!(
            out,
            "{:>3}  {:>12.6}  {:>14.9}  {:>8}  {:>14.6}  {:>12}  {:>12.6}",
            k + 1,
            b.design.duration() * b.design.frequency,
            b.design.duration(),
            b.design.shaper.len(),
            b.min_amplitude,
            margin,
            b.insensitivity
        );
    }
    if let Some(first) = branches.first() {
        let _ = writeln!(
            out,
            "I(limit) at limit {}; export one with `branch` = K",
            first.design.certificate.insensitivity.limit
        );
    }
    out
}
