//! Several manifests used as one (`--artifacts A --artifacts B`): the Make
//! Tea manifest split into its perception half and its policy half merges
//! back into what the whole file binds, and an entry two manifests bind is
//! an error that names both places.

use bladec_runtime::manifest::Manifest;
use bladec_runtime::{manifests, Vocabulary};
use std::path::{Path, PathBuf};

const DIR: &str = "tests/data/make-tea";

fn world() -> Vocabulary {
    let d = std::fs::read_to_string("../domains/make-tea/domain.bpddl").expect("domain");
    let p = std::fs::read_to_string("../domains/make-tea/problems/task6.bpddl").expect("problem");
    Vocabulary::load(&d, &p).expect("checks")
}

/// The committed manifest's text cut at its first `[[behavior]]`: the
/// fields and predicates, then the behaviors (with the field they read).
fn halves() -> (String, String) {
    let whole = std::fs::read_to_string(Path::new(DIR).join("artifacts.toml")).expect("manifest");
    let cut = whole.find("[[behavior]]").expect("the manifest binds behaviors");
    let policies = format!("version = 1\n\n[fields]\n\"frame\" = {{ shape = [1] }}\n\n{}", &whole[cut..]);
    (whole[..cut].to_string(), policies)
}

fn parse(name: &str, text: &str, vocab: &Vocabulary) -> Manifest {
    Manifest::parse(&PathBuf::from(DIR).join(name), text, vocab).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_perception_and_a_policy_manifest_merge_into_what_one_file_binds() {
    let vocab = world();
    let whole = Manifest::load(&Path::new(DIR).join("artifacts.toml"), &vocab).expect("valid");
    let (perception, policies) = halves();
    let merged = manifests::merge(vec![parse("perception.toml", &perception, &vocab), parse("policies.toml", &policies, &vocab)]).expect("no conflict");
    assert_eq!(merged.predicates, whole.predicates);
    assert_eq!(merged.behaviors, whole.behaviors);
    assert_eq!(merged.fields, whole.fields);
    assert!(!merged.predicates.is_empty() && !merged.behaviors.is_empty());
    // Either order gives the same bindings.
    let other = manifests::merge(vec![parse("policies.toml", &policies, &vocab), parse("perception.toml", &perception, &vocab)]).expect("no conflict");
    assert_eq!((other.predicates, other.behaviors), (whole.predicates, whole.behaviors));
}

#[test]
fn a_behavior_bound_by_two_manifests_is_an_error_naming_both() {
    let vocab = world();
    let (perception, policies) = halves();
    let again = format!(
        "{perception}\n[[behavior]]\nname = \"open-drawer\"\nmodel = \"models/done_policy.pt\"\ninputs = [\"frame\"]\ninput_shape = [1]\noutput_shape = [1]\n"
    );
    let e = manifests::merge(vec![parse("policies.toml", &policies, &vocab), parse("perception.toml", &again, &vocab)]).expect_err("bound twice");
    insta::assert_snapshot!(e.to_string(), @r"
    tests/data/make-tea/perception.toml:79:8: behavior `open-drawer` is bound twice: here and in tests/data/make-tea/policies.toml:50:8
      help: each behavior runs one policy: remove one of the two entries, or leave one manifest out
    ");
}

#[test]
fn a_predicate_bound_by_two_manifests_is_an_error_naming_both() {
    let vocab = world();
    let (perception, _) = halves();
    let sensors = "version = 1\n\n[[predicate]]\nname = \"holding\"\nsource = \"sensor\"\n";
    let e = manifests::merge(vec![parse("perception.toml", &perception, &vocab), parse("sensors.toml", sensors, &vocab)]).expect_err("bound twice");
    insta::assert_snapshot!(e.to_string(), @r"
    tests/data/make-tea/sensors.toml:4:8: predicate `holding` is bound twice: here and in tests/data/make-tea/perception.toml:54:8
      help: each predicate takes its value from one manifest: remove one of the two entries
    ");
}

#[test]
fn a_field_with_two_shapes_is_an_error() {
    let vocab = world();
    let (_, policies) = halves();
    let wide = "version = 1\n[fields]\n\"frame\" = { shape = [2] }\n";
    let e = manifests::merge(vec![parse("policies.toml", &policies, &vocab), parse("wide.toml", wide, &vocab)]).expect_err("two shapes");
    insta::assert_snapshot!(e.to_string(), @r"
    tests/data/make-tea/wide.toml:3:1: field `frame` has 2 values here but 1 in tests/data/make-tea/policies.toml:4:1
      help: a field is one observation feature: both manifests must give it the same shape
    ");
}

#[test]
fn loading_several_files_reads_each_and_a_bad_one_is_reported_at_its_line() {
    let vocab = world();
    let dir = std::env::temp_dir().join(format!("bladec-manifests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let good = dir.join("good.toml");
    let bad = dir.join("bad.toml");
    std::fs::write(&good, "version = 1\n").expect("write");
    std::fs::write(&bad, "version = 1\n\n[[behavior]]\nname = \"fly-away\"\nmodel = \"m.pt\"\ninput_shape = [1]\noutput_shape = [1]\n").expect("write");
    let one = manifests::load(std::slice::from_ref(&good), &vocab).expect("an empty manifest is valid");
    assert!(one.predicates.is_empty() && one.behaviors.is_empty());
    let e = manifests::load(&[good, bad.clone()], &vocab).expect_err("the second is invalid");
    assert_eq!((e.file.as_path(), e.line, e.column), (bad.as_path(), 4, 8), "{e}");
    assert!(manifests::load(&[], &vocab).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}
