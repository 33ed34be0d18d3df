fn main() {
    println!("inbetween");
}
