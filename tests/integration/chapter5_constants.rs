//! Which constants the thesis's Tables 5.1/5.2 were computed with: ours
//! (point-mass hover 20 W, blends at 0.80 g) or those its powers imply
//! (hover 80 W, blends at 1.2 g).

use coreg::experiments::chapter5::{build_table, power_log_error, Ch5Constants};
use coreg::model::Params;
use std::path::Path;

/// Measured: mean |ln(ours / thesis)| of the twelve average and maximum
/// powers is 1.75 with our constants (a factor of about 5.7 off) and 0.20
/// with the thesis-implied ones (about 20 %) on Table 5.1. So the thesis used
/// a hover power near 80 W, four times the momentum-theory hover power of our
/// Hummingbird, and blends near 1.2 g. With the thesis-implied hover power
/// but our 0.8 g blends the error stays above the thesis-implied one: the
/// acceleration matters too.
#[test]
fn thesis_tables_match_the_thesis_implied_constants() {
    let v = Params::hummingbird().vehicle;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions");
    let ours = Ch5Constants::ours(&v).unwrap();
    let implied = Ch5Constants::thesis_implied(&v).unwrap();
    assert!(
        (ours.hover_power - 20.1).abs() < 0.5,
        "our hover {}",
        ours.hover_power
    );
    assert!((implied.hover_power - 80.0).abs() < 1e-9);
    for pseudo in [false, true] {
        let e_ours = power_log_error(&build_table(&ours, &dir, pseudo).unwrap());
        let e_impl = power_log_error(&build_table(&implied, &dir, pseudo).unwrap());
        eprintln!("pseudo {pseudo}: power log error ours {e_ours:.3}, thesis-implied {e_impl:.3}");
        assert!(e_ours > 1.0, "ours {e_ours}");
        assert!(e_impl < 0.4, "thesis-implied {e_impl}");
        // Hover power alone (our 0.8 g blends) does not close the gap as well.
        let mut half = implied.clone();
        half.limits = ours.limits;
        let e_half = power_log_error(&build_table(&half, &dir, pseudo).unwrap());
        eprintln!("pseudo {pseudo}: thesis hover with our blends {e_half:.3}");
        assert!(e_half > e_impl, "hover-only {e_half} vs {e_impl}");
    }
}
