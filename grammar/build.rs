//! Build script: compiles the lalrpop s-expression grammar (`src/sexpr.lalrpop`).

fn main() {
    lalrpop::Configuration::new().use_cargo_dir_conventions().process().expect("lalrpop grammar must compile");
}
