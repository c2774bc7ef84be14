//! synth: the optimization loop and its outputs.
