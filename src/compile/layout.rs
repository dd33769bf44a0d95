//! The features of each `[curve]` form in ascending order (zeros and humps
//! interleaved) and which one sits at the model frequency: what the exact
//! system, its seeds and its requirements are laid out by.

use crate::spec::{AtModel, CurveForm};

/// A curve feature in ascending order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Zero,
    Hump,
}

/// The curve's features (ascending) and which one is pinned at the model frequency.
pub(super) fn feature_layout(form: CurveForm) -> Option<(Vec<Kind>, usize)> {
    let (n, pinned) = match form {
        CurveForm::Humps(n) => (n, n as usize),
        CurveForm::Skewed {
            below,
            above,
            at_model: AtModel::Zero,
        } => (below + above, 2 * below as usize),
        CurveForm::Skewed {
            below,
            above,
            at_model: AtModel::Hump,
        } => (below + above + 1, 2 * below as usize + 1),
        CurveForm::Derivatives(_) => return None,
    };
    let kinds = (0..2 * n as usize + 1)
        .map(|j| if j % 2 == 0 { Kind::Zero } else { Kind::Hump })
        .collect();
    Some((kinds, pinned))
}
