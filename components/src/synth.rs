//! A stable seed derivation, so that each network of a scenario draws from
//! its own stream (the data sets it draws are in `affcore_gwr::datasets`).

/// A per-item seed from a run seed and the item's name (FNV-1a of the name,
/// mixed with splitmix64): stable across runs, builds and thread counts.
pub fn derive_seed(seed: u64, name: &str) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in name.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = seed ^ hash;
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
