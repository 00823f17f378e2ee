//! The Table I experiment of annex A.
