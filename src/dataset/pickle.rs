//! The info files' pickle: a JSON value written as Python's pickle protocol
//! 3, with the matrices and vectors the mmdet3d-style loaders use as numpy
//! arrays rather than lists. SurroundOcc's `get_data_info` reads
//! `cam_intrinsic.shape` and mmdet3d's `get_ann_info` indexes `gt_boxes`
//! with a boolean mask, both of which need arrays. serde-pickle writes plain
//! Python values only, so this writer emits the opcodes itself (the pickle
//! format of CPython's `Lib/pickletools.py`): an array is
//! `numpy.array(nested_list)` (float64 from floats) and an empty annotation
//! array `numpy.zeros(shape, dtype)`, each a GLOBAL called by REDUCE. The
//! JSON twin keeps lists; the pickle of the twin is the pickle, byte for byte
//! (which `kennel validate` checks).

use serde_json::Value;

/// Keys whose non-empty list values become `numpy.array(value)`.
pub const ARRAY_KEYS: [&str; 5] = [
    "cam_intrinsic",
    "sensor2lidar_rotation",
    "sensor2lidar_translation",
    "lidar2cam",
    "lidar2grid",
];

/// Keys whose empty list values become `numpy.zeros(shape, dtype)`: the
/// nuScenes-style box annotations, which kennel has none of (occupancy is
/// its ground truth) but mmdet3d's annotation step indexes.
pub const EMPTY_ARRAYS: [(&str, &[u32], &str); 6] = [
    ("gt_boxes", &[0, 7], "float64"),
    ("gt_velocity", &[0, 2], "float64"),
    ("gt_names", &[0], "<U1"),
    ("num_lidar_pts", &[0], "int64"),
    ("num_radar_pts", &[0], "int64"),
    ("valid_flag", &[0], "bool"),
];

// the opcodes used (pickletools' names)
const PROTO: u8 = 0x80;
const STOP: u8 = b'.';
const NONE: u8 = b'N';
const NEWTRUE: u8 = 0x88;
const NEWFALSE: u8 = 0x89;
const BININT: u8 = b'J';
const LONG1: u8 = 0x8a;
const BINFLOAT: u8 = b'G';
const BINUNICODE: u8 = b'X';
const EMPTY_LIST: u8 = b']';
const EMPTY_DICT: u8 = b'}';
const MARK: u8 = b'(';
const APPENDS: u8 = b'e';
const SETITEMS: u8 = b'u';
const TUPLE: u8 = b't';
const TUPLE1: u8 = 0x85;
const TUPLE2: u8 = 0x86;
const GLOBAL: u8 = b'c';
const REDUCE: u8 = b'R';

/// The pickle (protocol 3) of `v`, with [`ARRAY_KEYS`] and [`EMPTY_ARRAYS`]
/// as numpy arrays.
pub fn to_pickle(v: &Value) -> Vec<u8> {
    let mut out = vec![PROTO, 3];
    value(&mut out, v);
    out.push(STOP);
    out
}

fn value(out: &mut Vec<u8>, v: &Value) {
    match v {
        Value::Null => out.push(NONE),
        Value::Bool(b) => out.push(if *b { NEWTRUE } else { NEWFALSE }),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                int(out, i as i128);
            } else if let Some(u) = n.as_u64() {
                int(out, u as i128);
            } else {
                out.push(BINFLOAT);
                out.extend_from_slice(&n.as_f64().unwrap_or(f64::NAN).to_be_bytes());
            }
        }
        Value::String(s) => string(out, s),
        Value::Array(items) => {
            out.push(EMPTY_LIST);
            if !items.is_empty() {
                out.push(MARK);
                for x in items {
                    value(out, x);
                }
                out.push(APPENDS);
            }
        }
        Value::Object(map) => {
            out.push(EMPTY_DICT);
            if !map.is_empty() {
                out.push(MARK);
                for (k, x) in map {
                    string(out, k);
                    keyed(out, k, x);
                }
                out.push(SETITEMS);
            }
        }
    }
}

/// A dictionary entry's value: an array where the key says so.
fn keyed(out: &mut Vec<u8>, key: &str, v: &Value) {
    let list = v.as_array();
    if ARRAY_KEYS.contains(&key) && list.is_some_and(|l| !l.is_empty()) {
        global(out, "array");
        value(out, v);
        out.extend_from_slice(&[TUPLE1, REDUCE]);
    } else if let (Some((_, shape, dtype)), Some(true)) = (
        EMPTY_ARRAYS.iter().find(|(k, _, _)| *k == key),
        list.map(|l| l.is_empty()),
    ) {
        global(out, "zeros");
        out.push(MARK);
        for &d in *shape {
            int(out, d as i128);
        }
        out.push(TUPLE);
        string(out, dtype);
        out.extend_from_slice(&[TUPLE2, REDUCE]);
    } else {
        value(out, v);
    }
}

fn global(out: &mut Vec<u8>, name: &str) {
    out.push(GLOBAL);
    out.extend_from_slice(format!("numpy\n{name}\n").as_bytes());
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.push(BINUNICODE);
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// An integer: BININT (4 bytes, signed) where it fits, else LONG1 (the
/// shortest little-endian two's complement).
fn int(out: &mut Vec<u8>, i: i128) {
    if let Ok(small) = i32::try_from(i) {
        out.push(BININT);
        out.extend_from_slice(&small.to_le_bytes());
        return;
    }
    let bytes = i.to_le_bytes();
    let mut n = bytes.len();
    // drop sign-extension bytes while the next lower byte keeps the sign
    while n > 1 {
        let (top, below) = (bytes[n - 1], bytes[n - 2]);
        if (top == 0 && below & 0x80 == 0) || (top == 0xff && below & 0x80 != 0) {
            n -= 1;
        } else {
            break;
        }
    }
    out.extend_from_slice(&[LONG1, n as u8]);
    out.extend_from_slice(&bytes[..n]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn plain_values_read_back_as_serde_pickle_reads_them() {
        // no array keys: every opcode here is plain Python, which serde-pickle decodes
        let v = json!({
            "token": "0000_campus_day_000005",
            "timestamp": 1_700_000_000_500_000i64,
            "small": -7,
            "big_negative": -3_000_000_000i64,
            "most_negative": i64::MIN,
            "large": 1u64 << 62,
            "x": [0.1, -2.5e-9, 1e300],
            "empty": [],
            "nested": {"none": null, "t": true, "f": false, "e": {}},
            "unicode": "größe",
        });
        let back: Value = serde_pickle::from_slice(&to_pickle(&v), Default::default()).unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn matrices_become_numpy_array_calls_and_empty_boxes_zeros() {
        let v = json!({"cam_intrinsic": [[1.5]], "gt_boxes": [], "distortion": []});
        let mut want = vec![PROTO, 3, EMPTY_DICT, MARK];
        let s = |w: &mut Vec<u8>, t: &str| {
            w.push(b'X');
            w.extend_from_slice(&(t.len() as u32).to_le_bytes());
            w.extend_from_slice(t.as_bytes());
        };
        // keys in the map's order (serde_json sorts them)
        s(&mut want, "cam_intrinsic");
        want.extend_from_slice(b"cnumpy\narray\n");
        want.extend_from_slice(&[EMPTY_LIST, MARK, EMPTY_LIST, MARK, b'G']);
        want.extend_from_slice(&1.5f64.to_be_bytes());
        want.extend_from_slice(&[APPENDS, APPENDS, TUPLE1, REDUCE]);
        s(&mut want, "distortion");
        want.push(EMPTY_LIST);
        s(&mut want, "gt_boxes");
        want.extend_from_slice(b"cnumpy\nzeros\n(J\0\0\0\0J\x07\0\0\0t");
        s(&mut want, "float64");
        want.extend_from_slice(&[TUPLE2, REDUCE, SETITEMS, STOP]);
        assert_eq!(to_pickle(&v), want);
        // a null intrinsic (PAL's) stays None
        assert_eq!(
            to_pickle(&json!({"cam_intrinsic": null}))[..],
            [
                &[PROTO, 3, EMPTY_DICT, MARK][..],
                b"X\x0d\0\0\0cam_intrinsicNu."
            ]
            .concat()
        );
    }

    #[test]
    fn long_integers_take_the_shortest_twos_complement() {
        let enc = |i: i128| {
            let mut o = Vec::new();
            int(&mut o, i);
            o
        };
        assert_eq!(enc(-1), [BININT, 0xff, 0xff, 0xff, 0xff]);
        assert_eq!(enc(1 << 31), [LONG1, 5, 0, 0, 0, 0x80, 0]);
        assert_eq!(
            enc(-(1 << 31) - 1),
            [LONG1, 5, 0xff, 0xff, 0xff, 0x7f, 0xff]
        );
        assert_eq!(enc(1 << 40), [LONG1, 6, 0, 0, 0, 0, 0, 1]);
    }
}
