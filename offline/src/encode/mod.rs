//! A [`Character`](crate::Character) (plus the optional motion and basis sections) into pack
//! bytes, in the layout `docs/FORMAT.md` specifies.

mod pack;
pub mod texture_coordinates;
pub mod triangle_order;

pub use pack::*;
