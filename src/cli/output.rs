//! Output formats shared by every subcommand: a readable table, JSON or CSV.
