//! Element quality (in progress).
