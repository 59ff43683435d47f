//! `_HASH_CHECK`: PX4's hash of the parameter set, which QGC compares with
//! the hash of its cached copy to skip the download (PX4
//! `param_hash_check`: CRC-32 over each parameter's name bytes and its four
//! value bytes, in name order, without the initial and final inversion of
//! the zlib CRC; QGC computes the same over its cache, a map sorted by name).

use super::ParamValue;

/// The reserved name PX4 serves the hash under.
pub const HASH_CHECK: &str = "_HASH_CHECK";

/// Continue the CRC-32 (reflected polynomial 0xEDB88320) `crc` over `bytes`.
fn crc32_part(bytes: &[u8], mut crc: u32) -> u32 {
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    crc
}

/// The hash of `(name, value)` pairs, taken in byte-wise name order.
pub fn param_hash<'a>(params: impl Iterator<Item = (&'a str, ParamValue)>) -> u32 {
    let mut all: Vec<(&str, ParamValue)> = params.collect();
    all.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    all.iter().fold(0, |crc, (name, v)| {
        crc32_part(&v.to_le_bytes(), crc32_part(name.as_bytes(), crc))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_matches_the_reference_table_form() {
        // The standard check value of CRC-32 is 0xCBF43926 for "123456789"
        // with initial and final inversion; without them (PX4's crc32part
        // from 0) the same register gives this value.
        let with_inversion = !crc32_part(b"123456789", !0);
        assert_eq!(with_inversion, 0xCBF4_3926);
        assert_eq!(crc32_part(b"", 0), 0);
    }

    #[test]
    fn hash_is_order_free_and_value_sensitive() {
        let a = [("B", ParamValue::Int(1)), ("A", ParamValue::Real(2.0))];
        let b = [("A", ParamValue::Real(2.0)), ("B", ParamValue::Int(1))];
        assert_eq!(param_hash(a.into_iter()), param_hash(b.into_iter()));
        let c = [("A", ParamValue::Real(2.5)), ("B", ParamValue::Int(1))];
        assert_ne!(param_hash(b.into_iter()), param_hash(c.into_iter()));
    }
}
