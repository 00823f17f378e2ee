//! SVG pictures of a world, the planner's tree(s) and formation snapshots along the path, in the
//! style of annex A's figures.
