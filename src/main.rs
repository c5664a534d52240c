fn main() -> std::process::ExitCode {
    foamgrowth::cli::main()
}
