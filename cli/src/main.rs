//! `estimator`: the command-line program of the estimator workspace; see
//! [`estimator_cli::program`].

fn main() -> std::process::ExitCode {
    estimator_cli::program::estimator()
}
