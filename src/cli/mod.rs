//! The batch interface: one function per subcommand of the `inbetween` binary.
