//! What comes in over Zenoh (`tradr/{robot}/operator_command`, `.../formation_plan`) is outside
//! bytes: any of them give a message that passes its own check or a refusal, never a panic, and
//! a message let in survives a write and a second read unchanged.
#![no_main]

use bridge::inbound::decode;
use ipc::{FormationPlan, OperatorCommand};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = decode::<FormationPlan>(data) {
        assert!(p.is_valid());
        let again: FormationPlan =
            decode(&serde_json::to_vec(&p).expect("JSON")).expect("a plan let in reads back");
        assert_eq!(again, p);
    }
    if let Ok(c) = decode::<OperatorCommand>(data) {
        assert!(c.is_valid());
        let again: OperatorCommand =
            decode(&serde_json::to_vec(&c).expect("JSON")).expect("a command let in reads back");
        assert_eq!(again, c);
    }
});
