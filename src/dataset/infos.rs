//! The info files for the SurroundOcc / EFFOcc loaders (pickle + JSON twin),
//! and dataset.json.

use serde_json::{json, Value};

/// Base of the info timestamps (int microseconds): sequence i starts at
/// EPOCH_US + i hours, so infos sort by sequence, then by time.
pub const EPOCH_US: i64 = 1_700_000_000_000_000;

/// Timestamp (us) of frame time `t_s` of sequence `seq_index`.
pub fn timestamp_us(seq_index: u32, t_s: f64) -> i64 {
    EPOCH_US + seq_index as i64 * 3_600_000_000 + (t_s * 1e6).round() as i64
}

/// The pickle bytes of `{"infos": [...], "metadata": {...}}` (protocol 3,
/// matrices as numpy arrays: [`super::pickle`]).
pub fn to_pickle(v: &Value) -> Vec<u8> {
    super::pickle::to_pickle(v)
}

/// The top-level info document.
pub fn info_document(infos: Vec<Value>) -> Value {
    json!({"infos": infos, "metadata": {"version": format!("kennel-{}", env!("CARGO_PKG_VERSION"))}})
}
