//! Importers: each turns a source format into a [`crate::Character`].
//!
//! - [`obj`]: a folder or glob of per-frame OBJ files (one frame per file, same faces in each).
//! - [`gltf`]: glTF 2.0 morph-target and skinned animations, baked to frames.
//! - [`weld`]: merges coincident vertices (UV seams, triangle soup) and keeps the map back.
//! - [`bvh`]: BVH motion capture (skeleton hierarchy and channels), for the performer's retargeting.

pub mod bvh;
pub mod gltf;
pub mod obj;
pub mod weld;

use std::cmp::Ordering;

/// Orders strings the way people number files: `frame2` before `frame10`. Runs of digits compare
/// by value, everything else by character.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (trim_zeros(&a[..da]), trim_zeros(&b[..db]));
                let by_value = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                // Equal values: fewer leading zeros first, so the order stays total.
                let ord = by_value.then_with(|| da.cmp(&db));
                if ord != Ordering::Equal {
                    return ord;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn trim_zeros(digits: &[u8]) -> &[u8] {
    let zeros = digits.iter().take_while(|&&c| c == b'0').count();
    &digits[zeros..]
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn natural_order_numbers_by_value() {
        let mut names = vec![
            "frame10.obj",
            "frame2.obj",
            "frame1.obj",
            "frame02.obj",
            "frame100.obj",
            "a.obj",
        ];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            [
                "a.obj",
                "frame1.obj",
                "frame2.obj",
                "frame02.obj",
                "frame10.obj",
                "frame100.obj"
            ]
        );
    }
}
