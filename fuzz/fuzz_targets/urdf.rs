//! URDF loader: arbitrary bytes (UTF-8 lossy) → `Model::from_urdf_str`; a model that loads must
//! also survive `Data::new`, forward kinematics and RNEA at q = 0.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdectl_model::{forward_kinematics, rnea, Data, Model};

fuzz_target!(|bytes: &[u8]| {
    let text = String::from_utf8_lossy(bytes);
    let Ok(model) = Model::from_urdf_str(&text) else { return };
    let n = model.nv();
    let mut data = Data::new(&model);
    let zero = vec![0.0; n];
    let _ = forward_kinematics(&model, &mut data, &zero);
    let _ = rnea(&model, &mut data, &zero, &zero, &zero);
});
