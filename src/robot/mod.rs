//! The two-link flexible-joint robot (SPEC §4).
