//! Which cells of [`super::Edmd`]'s grid hold a particle: one bit per cell, stored by rows
//! along x with the periodic neighbours of a row's two end cells repeated as ghost bits,
//! so that the bits of any run of up to three cells x − 1 … x + 1 come out of one
//! unaligned 32-bit load and a shift, whatever x (no branch for the periodic wrap).
//!
//! A neighbourhood search reads 9 (or, after a cell crossing, 3 or 9) such runs instead of
//! testing 27 bits one by one: the search's occupancy pass was a third of its instructions.
//! Hand-written because it is a few lines of bit layout specific to this grid.

/// Occupancy bits of an `nc`³ grid (nc >= 3).
#[derive(Clone, Debug)]
pub(crate) struct Occupancy {
    nc: usize,
    /// Bytes per row: bits 0 … nc + 1 (bit 0 = cell nc − 1, bit x + 1 = cell x, bit nc + 1 =
    /// cell 0) and room for a 4-byte load at any of them.
    stride: usize,
    bytes: Vec<u8>,
}

impl Occupancy {
    pub(crate) fn new(nc: usize) -> Occupancy {
        debug_assert!(nc >= 3);
        let stride = (nc + 2).div_ceil(8) + 4;
        Occupancy {
            nc,
            stride,
            bytes: vec![0; nc * nc * stride],
        }
    }

    /// Every cell empty.
    pub(crate) fn clear_all(&mut self) {
        self.bytes.iter_mut().for_each(|b| *b = 0);
    }

    /// Heap bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.bytes.capacity()
    }

    #[inline]
    fn put(&mut self, row: usize, bit: usize, on: bool) {
        let b = &mut self.bytes[row * self.stride + (bit >> 3)];
        let m = 1u8 << (bit & 7);
        if on {
            *b |= m;
        } else {
            *b &= !m;
        }
    }

    /// Mark cell x of row `row` (= z nc + y) occupied (`on`) or empty.
    #[inline]
    pub(crate) fn set(&mut self, row: usize, x: usize, on: bool) {
        self.put(row, x + 1, on);
        if x == 0 {
            self.put(row, self.nc + 1, on);
        } else if x + 1 == self.nc {
            self.put(row, 0, on);
        }
    }

    /// Bits of the `width` (1 … 3) cells x0, x0 + 1, … of row `row`, periodic in x, for
    /// x0 >= −1 and x0 + width <= nc + 1: bit k is cell x0 + k.
    #[inline]
    pub(crate) fn run(&self, row: usize, x0: isize, width: u32) -> u32 {
        let p = (x0 + 1) as usize;
        let o = row * self.stride + (p >> 3);
        let w = u32::from_le_bytes(
            self.bytes[o..o + 4]
                .try_into()
                .expect("a 4-byte slice converts to [u8; 4]"),
        );
        (w >> (p & 7)) & ((1 << width) - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against a plain boolean grid: every run at every start, after random updates.
    #[test]
    fn runs_match_a_plain_grid() {
        for nc in [3usize, 4, 7, 8, 9, 63, 64, 65, 70] {
            let mut occ = Occupancy::new(nc);
            let mut plain = vec![false; nc * nc * nc];
            let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ nc as u64;
            for _ in 0..4 * nc * nc {
                // xorshift: a reproducible stream of updates
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let cell = (state % (nc * nc * nc) as u64) as usize;
                let on = (state >> 40) & 1 == 1;
                plain[cell] = on;
                occ.set(cell / nc, cell % nc, on);
            }
            for row in 0..nc * nc {
                for x0 in -1..=(nc as isize - 1) {
                    for width in 1..=3u32 {
                        if x0 + width as isize > nc as isize + 1 {
                            continue;
                        }
                        let want: u32 = (0..width)
                            .map(|k| {
                                let x = (x0 + k as isize).rem_euclid(nc as isize) as usize;
                                (plain[row * nc + x] as u32) << k
                            })
                            .sum();
                        assert_eq!(occ.run(row, x0, width), want, "nc {nc} row {row} x0 {x0}");
                    }
                }
            }
            occ.clear_all();
            assert!((0..nc * nc).all(|r| occ.run(r, -1, 3) == 0));
        }
    }
}
