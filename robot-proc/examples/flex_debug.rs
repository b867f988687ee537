use nalgebra::Vector6;
use robot_proc::flexible::analyse::linearise;
use robot_proc::flexible::{FlexibleData, FlexibleModel};
fn main() {
    let model = FlexibleModel::tx200_default().unwrap();
    let mut data = FlexibleData::new(&model);
    let q = Vector6::from([0.0f64, 45.0, 90.0, 0.0, 45.0, 0.0].map(f64::to_radians));
    let lin = linearise(&model, &mut data, &q).unwrap();
    for i in 0..30 { println!("{:12} M {:12.4e} K {:12.4e} x {:12.4e}", model.free_names[i], lin.mass[(i,i)], lin.stiffness[(i,i)], lin.x_eq[i]); }
    println!("{:?}", lin.mass.symmetric_eigenvalues().as_slice());
}
