//! Every known answer of docs/model.md §6–7 (see `foamgrowth::verify` and docs/verification.md).

use foamgrowth::verify::{self, Check};

fn assert_holds(c: Check) {
    assert!(
        c.passed,
        "{}: {} — measured {:e}, wanted {}",
        c.id, c.what, c.measured, c.criterion
    );
}

#[test]
fn table1_from_table2() {
    assert_holds(verify::table1_from_table2());
}
#[test]
fn unit_cell_table() {
    assert_holds(verify::unit_cell_table());
}
#[test]
fn newtonian_spheres_closed_form() {
    assert_holds(verify::newtonian_spheres_closed_form());
}
#[test]
fn newtonian_circles_closed_form() {
    assert_holds(verify::newtonian_circles_closed_form());
}
#[test]
fn circles_split_by_area_self_similar() {
    assert_holds(verify::circles_split_by_area_self_similar());
}
#[test]
fn early_growth_rates() {
    assert_holds(verify::early_growth_rates());
}
#[test]
fn early_growth_acceleration() {
    assert_holds(verify::early_growth_acceleration());
}
#[test]
fn prescribed_kinematics_stretch() {
    assert_holds(verify::prescribed_kinematics_stretch());
}
#[test]
fn shell_gas_conservation_and_limit() {
    verify::shell_gas_conservation_and_limit()
        .into_iter()
        .for_each(assert_holds);
}
#[test]
fn spheres_scale_invariance() {
    assert_holds(verify::spheres_scale_invariance());
}
#[test]
fn ostwald_ripening() {
    assert_holds(verify::ostwald_ripening());
}
#[test]
fn monodisperse_limit() {
    assert_holds(verify::monodisperse_limit());
}
#[test]
fn grid_convergence_order() {
    assert_holds(verify::grid_convergence_order());
}
#[test]
fn tolerance_convergence() {
    assert_holds(verify::tolerance_convergence());
}
