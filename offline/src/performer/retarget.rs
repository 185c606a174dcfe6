//! Retargeting BVH clips onto the performer (placeholder, filled in next).
