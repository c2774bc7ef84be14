fn main() {
    eprintln!("unwrap: not built yet");
    std::process::exit(1);
}
