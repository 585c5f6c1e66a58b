//! CI mode of the fuzzer (`examples/fuzz/`): 2·10⁴ mutated scenario files and LMI builder inputs,
//! validation only. No input may panic, every rejection must be a typed error naming a scenario
//! key, and the mutations must reach past the parser (accepted, out-of-range and parse kinds all
//! occur, the `[control]` section among them).

#[path = "../examples/fuzz/harness.rs"]
mod harness;

#[test]
fn twenty_thousand_mutated_inputs_end_in_typed_errors_or_acceptance() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/scenarios");
    let seeds = harness::load_seeds(&dir).unwrap();
    let tally = harness::fuzz(&seeds, 20_000, 16, &mut |_, _| {});
    assert_eq!(tally.inputs, 20_000);
    assert_eq!(tally.panic_count(), 0, "{:#?}", tally.panics);
    assert!(tally.unnamed.is_empty(), "{:#?}", tally.unnamed);
    for kind in [
        "scenario accepted",
        "scenario parse: syntax",
        "scenario parse: wrong type",
        "scenario parse: unknown key",
        "scenario out of range",
        "scenario invalid",
        "scenario out of range: control.",
        "scenario out of range: integrator.dt_s",
        "lmi accepted",
        "lmi Shape",
        "lmi NonFinite",
    ] {
        assert!(
            tally.count(kind) > 0,
            "no input of kind {kind}: {:#?}",
            tally.kinds
        );
    }
}
