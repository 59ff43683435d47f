//! LSPB (linear segments with parabolic blends) trajectory generator in R^3,
//! thesis Chapter 5, eqs. 5.1-5.14 and Algorithm 3.
// OWNER: trajectory helper (issue 4). Placeholder until it lands.
