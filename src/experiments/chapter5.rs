//! Thesis Chapter 5 reproductions: `trajgen`, Tables 5.1 and 5.2, Figs. 5.2-5.5.
// OWNER: trajectory helper. Placeholder until it lands.
