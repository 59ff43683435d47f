//! PNG figures (plotters with an ab_glyph font): line plots and 3D paths.
// OWNER: metrics helper. Placeholder until it lands.
