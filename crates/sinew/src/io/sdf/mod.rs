//! SDF (placeholder while building)
