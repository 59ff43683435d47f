//! The few operating-system calls the shell makes, each written once:
//! signal handling ([`signals`], with `signal-hook`) and the process's CPU
//! time ([`cpu`], `getrusage`). The only `unsafe` of the shell lives here.

pub mod cpu;
pub mod signals;
