//! The one rule of every front end: a path that exists wins over a built-in name.
//!
//! The only test of this binary, since it changes the process's current folder.

use sinew::io::builtin::{builtin, resolve};

#[test]
fn a_path_that_exists_wins_over_a_builtin_name() {
    let dir = std::env::temp_dir().join(format!("sinew-builtin-rule-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::env::set_current_dir(&dir).unwrap();
    assert_eq!(resolve("panda").map(|b| b.name), Some("panda"));
    std::fs::write(dir.join("panda"), "not a model").unwrap();
    assert!(resolve("panda").is_none(), "the file 'panda' must win");
    assert!(
        builtin("panda").is_some(),
        "the built-in itself is still there"
    );
    assert_eq!(resolve("ur5").map(|b| b.name), Some("ur5"));
    std::fs::remove_file(dir.join("panda")).unwrap();
    std::fs::create_dir(dir.join("iiwa")).unwrap();
    assert!(resolve("iiwa").is_none(), "a folder of that name wins too");
    assert!(resolve("no-such-builtin").is_none());
    std::env::set_current_dir(std::env::temp_dir()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}
