//! The checksum of cloudref's binary files (transport tables, fits, phase
//! textures, reference checkpoints, exports): 64-bit FNV-1a.

/// FNV-1a 64-bit hash of `b` (offset basis 0xcbf29ce484222325, prime
/// 0x100000001b3).
pub fn fnv1a64(b: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &x in b {
        h ^= x as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
