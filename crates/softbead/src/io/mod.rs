//! Writers for ParaView (VTU/PVD) and tables (CSV); pure functions over `std::io::Write`.
//!
//! - [`vtu`]: P2 volume meshes (quadratic tetrahedra, with per-subdomain point data
//!   where a field jumps across the particle surface), the particle surface
//!   (quadratic triangles) and the `.pvd` time index;
//! - [`vtu_read`]: reads back what [`vtu`] writes (tests, tools);
//! - [`csv`]: tables written a whole row at a time, and read back;
//! - [`atomic`]: replace a file by writing `NAME.tmp` and renaming it;
//! - [`base64`]: the encoding of VTK's inline binary arrays.
//!
//! Only [`atomic`] touches the file system; everything else reads `&str` or writes
//! into any `Write`, so the run directory decides names and places.

pub mod atomic;
pub mod base64;
pub mod csv;
pub mod vtu;
pub mod vtu_read;

pub use atomic::write_atomic;

use std::fmt::Write as _;

/// Appends `x` to `out` in the shortest text that parses back to the same `f64`.
///
/// Plain decimals (`0.25`, `3`, `-120.5`) for magnitudes in `[1e-5, 1e16)` and
/// zero, exponent form (`1.5e-7`, `2e20`) outside, so that no number turns into a
/// long run of zeros. Both forms of Rust's formatter are round-trip exact.
/// Non-finite values print as `NaN`, `inf`, `-inf`, which `str::parse` accepts.
pub fn push_shortest(out: &mut String, x: f64) {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
        let _ = write!(out, "{x}");
    } else {
        let _ = write!(out, "{x:e}");
    }
}

#[cfg(test)]
mod tests {
    use super::push_shortest;

    fn shortest(x: f64) -> String {
        let mut s = String::new();
        push_shortest(&mut s, x);
        s
    }

    #[test]
    fn shortest_round_trip_formatting() {
        assert_eq!(shortest(3.0), "3");
        assert_eq!(shortest(-0.25), "-0.25");
        assert_eq!(shortest(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(shortest(1.5e-7), "1.5e-7");
        assert_eq!(shortest(2e20), "2e20");
        assert_eq!(shortest(f64::NAN), "NaN");
        assert_eq!(shortest(f64::NEG_INFINITY), "-inf");
        let samples = [
            0.0,
            -0.0,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            5e-324,
            123456789.12345679,
            1e16 - 2.0,
            1e16,
            1e-5,
            9.99999e-6,
        ];
        for x in samples {
            let back: f64 = shortest(x).parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e} -> {}", shortest(x));
        }
    }
}
