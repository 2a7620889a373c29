//! Fixed-size arrays that refuse extra entries.
//!
//! serde reads `[f64; N]` as a tuple of N and toml then ignores whatever follows, so
//! `view_center_m = [0, 1, 2]` would silently become `[0, 1]`. These read a list and require its
//! exact length; the error carries the value's position, so the file's line is known.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// Exactly `N` numbers.
pub(crate) fn numbers<'de, D: Deserializer<'de>, const N: usize>(
    deserializer: D,
) -> Result<[f64; N], D::Error> {
    let list = Vec::<f64>::deserialize(deserializer)?;
    let len = list.len();
    list.try_into()
        .map_err(|_| D::Error::invalid_length(len, &format!("exactly {N} numbers").as_str()))
}
