//! The CRC32 of MAVLink FTP's `CalcFileCRC32` and of the component
//! metadata files' `fileCrc` / COMPONENT_METADATA `file_crc`: the reflected
//! polynomial 0xEDB88320 (as zlib's), but started at 0 and not inverted at
//! the end (PX4 `crc32part` in `src/lib/crc/crc32.c`, and the `crc_update`
//! of `src/lib/component_information/generate_crc.py`).

/// The 256 table entries of the reflected polynomial, built at compile time.
const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut k = i as u32;
        let mut bit = 0;
        while bit < 8 {
            k = if k & 1 != 0 {
                (k >> 1) ^ 0xEDB8_8320
            } else {
                k >> 1
            };
            bit += 1;
        }
        table[i] = k;
        i += 1;
    }
    table
};

/// Continue the CRC `crc` over `bytes` (start with 0).
pub fn crc32_update(crc: u32, bytes: &[u8]) -> u32 {
    bytes.iter().fold(crc, |crc, &b| {
        (crc >> 8) ^ TABLE[((crc ^ u32::from(b)) & 0xff) as usize]
    })
}

/// The MAVLink FTP CRC32 of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32_update(0, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_vectors() {
        // Reference: Python's zlib, which computes !update(!start, data):
        // hex(~zlib.crc32(b"123456789", 0xFFFFFFFF) & 0xFFFFFFFF) is
        // 0x2dfd2d88, the zero-start, non-inverted CRC.
        assert_eq!(crc32(b"123456789"), 0x2DFD_2D88);
        assert_eq!(crc32(b""), 0);
        // The standard CRC-32 check value 0xCBF43926 is what zlib's
        // inversions give: our register relates to it as the docs say.
        assert_eq!(!crc32_update(!0, b"123456789"), 0xCBF4_3926);
        // Chunked updates equal one pass (the server hashes in pieces).
        let data: Vec<u8> = (0..1000u32).map(|i| (i * 7 % 251) as u8).collect();
        let chunked = data.chunks(239).fold(0, crc32_update);
        assert_eq!(chunked, crc32(&data));
    }
}
