fn main() {
    println!("granfluid {}", env!("CARGO_PKG_VERSION"));
}
