//! The synchronization controller (placeholder while the model layer lands).
