//! What differs between two TOML tables, key by key: the refusals that say
//! why one config is not another (`generate` into another dataset's OUT,
//! `train --init` from another model's checkpoint).

/// The keys whose values differ between `a` and `b`, as `path old -> new`
/// (dotted paths under `prefix`, nested tables walked, sorted by key).
pub fn differences(prefix: &str, a: &toml::Table, b: &toml::Table) -> Vec<String> {
    let mut out = Vec::new();
    walk(prefix, a, b, &mut out);
    out
}

fn walk(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => walk(&path, x, y, out),
            (x, y) if x != y => {
                let show =
                    |v: Option<&toml::Value>| v.map_or("(none)".to_string(), |v| v.to_string());
                out.push(format!("{path} {} -> {}", show(x), show(y)));
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_changed_added_and_removed_keys() {
        let a: toml::Table = "x = 1\n[s]\ny = 2.5\nz = \"a\"".parse().unwrap();
        let b: toml::Table = "x = 1\n[s]\ny = 3.0\nw = true".parse().unwrap();
        assert_eq!(
            differences("", &a, &b),
            [
                "s.w (none) -> true",
                "s.y 2.5 -> 3.0",
                "s.z \"a\" -> (none)"
            ]
        );
        assert_eq!(differences("m", &a, &a), Vec::<String>::new());
        assert_eq!(
            differences("m", &toml::Table::new(), &a)[0],
            "m.s (none) -> { y = 2.5, z = \"a\" }"
        );
    }
}
