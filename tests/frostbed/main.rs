//! The one integration-test binary (one link, shared helpers). Topic modules below.

mod cli_help;
mod common;
mod pipeline;
mod pipeline_failed;
mod pipeline_membership;
mod report;
mod sim;
mod sim_determinism;
mod sim_edges;
mod sim_grid;
mod sim_profile;
mod sim_resume;
mod slurm_emit;
mod stages;
mod stages_sim;
mod store;
mod store_corpus;
mod store_crash;
mod store_locks;
mod store_scale;
mod store_support;
mod study;
mod theory_cli;
mod theory_extremes;
mod theory_pressures;
mod theory_reference;
