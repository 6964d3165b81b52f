//! The protocol crate's tests: the byte layouts against fixtures packed by franky-sim's own
//! packers (tools/gen_franka_fixtures.py), and the client against a fake robot on loopback that
//! misbehaves on purpose (wrong version, short and out-of-order packets, silence, bad replies).

mod client;
mod wire;
