//! Active tactile exploration (annex D).
