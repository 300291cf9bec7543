//! The Newtonian start-up pipe flow (CASES.md case 1) at R/dx = 8 against the Szymanski series.

use sprue::reference::StartupPipeFlow;
use sprue_tests::{pipe_errors, scene};

#[test]
fn newtonian_startup_pipe_flow_at_r_over_dx_8() {
    let exact = StartupPipeFlow::new(1e-3, 1e-6, 1e-4);
    let errs = pipe_errors(scene("poiseuille.json", &[]), exact.u_max(), |r, t| {
        exact.velocity(r, t)
    });
    for e in &errs {
        println!(
            "t = {:.3} s: L_inf {:.4} %, L2 {:.4} % of u_max",
            e.t,
            100.0 * e.linf,
            100.0 * e.l2
        );
    }
    assert_eq!(errs.len(), 5);
    for e in &errs {
        assert!(e.linf < 0.05, "t = {}: L_inf {}", e.t, e.linf);
    }
}
