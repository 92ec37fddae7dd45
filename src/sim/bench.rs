//! Benchmark (todo)
