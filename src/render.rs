//! (module under construction: see the issue for this stage)
