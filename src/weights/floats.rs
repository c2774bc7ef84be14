//! Stored half-precision floats to f32, for every importer: IEEE binary16 (`f16`) and bfloat16
//! (`bf16`) through the `half` crate, so the bit-level rules (subnormals, infinities, NaN) live
//! in one well-tested place. Both widen to f32 exactly.

/// An IEEE binary16 value from its bits.
pub(crate) fn f16_bits(bits: u16) -> f32 {
    half::f16::from_bits(bits).to_f32()
}

/// A bfloat16 value from its bits.
pub(crate) fn bf16_bits(bits: u16) -> f32 {
    half::bf16::from_bits(bits).to_f32()
}

/// Little-endian binary16 values (`bytes.len()` even) as f32.
pub(crate) fn f16_le(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(2).map(|b| f16_bits(u16::from_le_bytes([b[0], b[1]]))).collect()
}

/// Little-endian bfloat16 values (`bytes.len()` even) as f32.
pub(crate) fn bf16_le(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(2).map(|b| bf16_bits(u16::from_le_bytes([b[0], b[1]]))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The values the hand-written conversion this replaced produced, checked bit for bit:
    /// zeros, the smallest subnormal, the largest normal, infinities, one and a bf16 fraction.
    #[test]
    fn known_bits() {
        assert_eq!(f16_bits(0x0000).to_bits(), 0.0f32.to_bits());
        assert_eq!(f16_bits(0x8000).to_bits(), (-0.0f32).to_bits());
        assert_eq!(f16_bits(0x0001), 2f32.powi(-24));
        assert_eq!(f16_bits(0x83ff), -(1023.0 * 2f32.powi(-24)));
        assert_eq!(f16_bits(0x3c00), 1.0);
        assert_eq!(f16_bits(0x7bff), 65504.0);
        assert_eq!(f16_bits(0xfc00), f32::NEG_INFINITY);
        assert!(f16_bits(0x7e00).is_nan());
        assert_eq!(bf16_bits(0x3f80), 1.0);
        assert_eq!(bf16_bits(0xc0a0), -5.0);
        assert_eq!(bf16_bits(0x0001).to_bits(), 0x0001_0000);
        assert_eq!(f16_le(&[0x00, 0x3c, 0x00, 0xc0]), vec![1.0, -2.0]);
        assert_eq!(bf16_le(&[0x80, 0x3f]), vec![1.0]);
    }
}
