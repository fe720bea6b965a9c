//! Grain velocity samples in the plough frame (eq. 4.1; DESIGN §4.1, §5).
