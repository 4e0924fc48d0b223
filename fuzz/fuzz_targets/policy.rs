//! Policy files: any bytes are loaded or refused; a loaded policy's offers
//! are finite on any state.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let device = affcore::learning::ddpg::learning_device();
    if let Ok(policy) = affcore::learning::policy_file::parse(data, "fuzz.safetensors", &device) {
        assert!(policy.max_step > 0.0 && policy.max_step <= 1.0);
        for state in [[0.0f32; 4], [1.0, -1.0, 0.5, 0.5], [-1.0, 1.0, 0.0, 1.0]] {
            let action = policy.plain.act(state);
            assert!(action.is_finite(), "a loaded policy acts {action} on {state:?}");
        }
    }
});
