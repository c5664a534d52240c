//! The case file described as data: a JSON Schema generated from the types that
//! read it, and the Markdown reference `docs/cases.md` generated from that schema.
//!
//! The raw (as deserialized) case-file types of [`crate::io::case`] derive
//! `schemars::JsonSchema`; their doc comments, which state each key's meaning, unit,
//! allowed range and default, become the schema's descriptions. So the reference
//! cannot drift from the reader: a key added to the reader appears in the schema,
//! in `foamgrowth schema --markdown`, and (through the test that compares the two)
//! in `docs/cases.md`.
//!
//! The schema validates the TOML document read as JSON (tables as objects). It is
//! what TOML editors with schema support use (taplo, Even Better TOML: a
//! `#:schema ./case.schema.json` first line, or a `[[rule]]` in `.taplo.toml`). It
//! checks names, types and the enumerated values; the numeric ranges and the rules
//! between keys (one of `radii` and `volumes`, which keys a model takes) are checked
//! by `foamgrowth check` and stated in the descriptions.

use crate::io::case::RawCase;
use schemars::generate::SchemaSettings;
use serde_json::{Map, Value};
use std::fmt::Write as _;

/// The prose of `docs/cases.md` before the generated tables.
const INTRO: &str = include_str!("case_format.md");

/// The JSON Schema (draft 2020-12) of a case file.
///
/// Every key of the raw types is an `Option` (a missing key gets its default, or an
/// error naming it), which schemars writes as "this, or null". TOML has no null, so
/// the null alternatives are dropped; `model`, without which no case can be read, is
/// marked required.
pub fn case_schema() -> Value {
    let generator = SchemaSettings::draft2020_12().into_generator();
    let mut schema = generator.into_root_schema_for::<RawCase>().to_value();
    drop_null(&mut schema);
    if let Some(root) = schema.as_object_mut() {
        root.insert("required".into(), Value::Array(vec!["model".into()]));
    }
    schema
}

/// Remove the `null` alternatives from `v` and its subschemas.
fn drop_null(v: &mut Value) {
    match v {
        Value::Object(m) => {
            if let Some(Value::Array(types)) = m.get_mut("type") {
                types.retain(|t| t != "null");
                if types.len() == 1 {
                    let t = types.remove(0);
                    m.insert("type".into(), t);
                }
            }
            if let Some(Value::Array(e)) = m.get_mut("enum") {
                e.retain(|x| !x.is_null());
            }
            if let Some(Value::Array(any)) = m.get_mut("anyOf") {
                any.retain(|x| x.get("type").is_none_or(|t| t != "null") || x.as_object().is_some_and(|o| o.len() > 1));
                if any.len() == 1
                    && let Some(Value::Object(only)) = any.pop()
                {
                    m.remove("anyOf");
                    for (k, x) in only {
                        m.entry(k).or_insert(x);
                    }
                }
            }
            m.values_mut().for_each(drop_null);
        }
        Value::Array(a) => a.iter_mut().for_each(drop_null),
        _ => {}
    }
}

/// A TOML document as the JSON value the schema describes. Non-finite floats (TOML
/// `inf`, `nan`) become the strings `"inf"`, `"-inf"`, `"nan"`, dates their TOML text.
pub fn toml_to_json(v: &toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::String(s.clone()),
        toml::Value::Integer(i) => Value::from(*i),
        toml::Value::Float(f) if f.is_finite() => Value::from(*f),
        toml::Value::Float(f) => Value::String(crate::io::output::format_f64(*f)),
        toml::Value::Boolean(b) => Value::Bool(*b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => Value::Object(t.iter().map(|(k, v)| (k.clone(), toml_to_json(v))).collect()),
    }
}

/// The Markdown reference of the case file (`docs/cases.md`): the prose of
/// `src/io/case_format.md`, then one table per TOML table of the schema.
pub fn case_markdown() -> String {
    let schema = case_schema();
    let defs = schema
        .get("$defs")
        .and_then(Value::as_object)
        .cloned()
        .unwrap_or_default();
    let mut s = String::from(INTRO.trim_end());
    s.push_str("\n\n## Reference\n\n");
    s.push_str(
        "Generated from the code by `foamgrowth schema --markdown` (the JSON Schema itself: \
         `foamgrowth schema`). Every key is optional unless it says *required*; a number may \
         also be written `\"inf\"` where infinity is allowed.\n",
    );
    table(&mut s, "Top level", "", &schema, &defs);
    let empty = Map::new();
    let props = schema.get("properties").and_then(Value::as_object).unwrap_or(&empty);
    for (key, sub) in props {
        if let Some(def) = resolve(sub, &defs)
            && def.get("properties").is_some()
        {
            table(&mut s, &format!("`[{key}]`"), key, def, &defs);
            // Tables nested one level down (numerics.sampling).
            let inner = def.get("properties").and_then(Value::as_object).unwrap_or(&empty);
            for (k2, sub2) in inner {
                if let Some(d2) = resolve(sub2, &defs)
                    && let Some(variants) = d2.get("oneOf").and_then(Value::as_array)
                {
                    variants_table(&mut s, &format!("{key}.{k2}"), d2, variants, &defs);
                }
            }
        }
    }
    s
}

/// The definition a `$ref` (possibly inside `anyOf`) points to.
fn resolve<'a>(schema: &'a Value, defs: &'a Map<String, Value>) -> Option<&'a Value> {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        return defs.get(r.trim_start_matches("#/$defs/"));
    }
    None
}

/// One line of text: newlines of a doc comment joined.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The type of `schema` in words.
fn type_name(schema: &Value, defs: &Map<String, Value>) -> String {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        let name = r.trim_start_matches("#/$defs/");
        return match defs.get(name) {
            Some(d) if d.get("enum").is_some() || d.get("oneOf").is_some() && d.get("properties").is_none() => {
                type_name(d, defs)
            }
            _ => "table".into(),
        };
    }
    if let Some(e) = schema.get("enum").and_then(Value::as_array) {
        let v: Vec<String> = e.iter().map(|x| format!("`{x}`")).collect();
        return v.join(" \\| ");
    }
    if let Some(one) = schema.get("oneOf").and_then(Value::as_array) {
        if one.iter().all(|v| v.get("const").is_some()) {
            let v: Vec<String> = one.iter().map(|x| format!("`{}`", x["const"])).collect();
            return v.join(" \\| ");
        }
        return "table".into();
    }
    if let Some(any) = schema.get("anyOf").and_then(Value::as_array) {
        if any.iter().any(|v| v.get("pattern").is_some()) && any.iter().any(|v| v["type"] == "number") {
            return "number".into();
        }
        let v: Vec<String> = any.iter().map(|x| type_name(x, defs)).collect();
        return v.join(" or ");
    }
    match schema.get("type").and_then(Value::as_str) {
        Some("array") => match schema.get("items") {
            Some(items) => {
                let item = type_name(items, defs);
                // "array of numbers", and "array of array of numbers", not "numberss".
                if item.ends_with('s') {
                    format!("array of {item}")
                } else {
                    format!("array of {item}s")
                }
            }
            None => "array".into(),
        },
        Some("object") => "table".into(),
        Some(t) => t.into(),
        None => "any".into(),
    }
}

fn table(s: &mut String, title: &str, prefix: &str, def: &Value, defs: &Map<String, Value>) {
    let _ = write!(s, "\n### {title}\n\n");
    if !prefix.is_empty()
        && let Some(d) = def.get("description").and_then(Value::as_str)
    {
        let _ = write!(s, "{}\n\n", one_line(d));
    }
    rows(s, prefix, def, defs);
}

fn rows(s: &mut String, prefix: &str, def: &Value, defs: &Map<String, Value>) {
    s.push_str("| key | type | meaning |\n|---|---|---|\n");
    let empty = Map::new();
    let props = def.get("properties").and_then(Value::as_object).unwrap_or(&empty);
    let required: Vec<&str> = def
        .get("required")
        .and_then(Value::as_array)
        .map(|r| r.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    for (key, sub) in props {
        let dotted = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let mut text = sub
            .get("description")
            .and_then(Value::as_str)
            .map(one_line)
            .unwrap_or_default();
        if required.contains(&key.as_str()) && sub.get("const").is_none() {
            text = format!("*Required.* {text}");
        }
        let ty = match sub.get("const") {
            Some(c) => {
                text = "selects this form".into();
                format!("`{c}`")
            }
            None => type_name(sub, defs),
        };
        let _ = writeln!(s, "| `{dotted}` | {ty} | {} |", text.replace('|', "\\|"));
    }
}

fn variants_table(s: &mut String, path: &str, def: &Value, variants: &[Value], defs: &Map<String, Value>) {
    let _ = write!(s, "\n### `{path}`\n\n");
    if let Some(d) = def.get("description").and_then(Value::as_str) {
        let _ = write!(s, "{}\n\n", one_line(d));
    }
    for v in variants {
        let kind = v
            .pointer("/properties/kind/const")
            .and_then(Value::as_str)
            .unwrap_or("?");
        let desc = v
            .get("description")
            .and_then(Value::as_str)
            .map(one_line)
            .unwrap_or_default();
        let _ = write!(s, "`kind = \"{kind}\"`: {desc}\n\n");
        rows(s, path, v, defs);
        s.push('\n');
    }
    // One blank line between tables, none at the end.
    while s.ends_with("\n\n") {
        s.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schema_names_every_table_and_key() {
        let s = case_schema();
        assert_eq!(s["title"], "foamgrowth case file");
        assert_eq!(s["additionalProperties"], false);
        for key in [
            "model", "title", "fluid", "physical", "bubbles", "numerics", "sweep", "plot",
        ] {
            assert!(s["properties"].get(key).is_some(), "{key}");
        }
        let fluid = &s["$defs"]["RawFluid"];
        assert!(
            fluid["properties"]["De"]["description"]
                .as_str()
                .unwrap()
                .contains("Default 9")
        );
        assert_eq!(fluid["additionalProperties"], false);
    }

    #[test]
    fn markdown_has_one_row_per_key() {
        let md = case_markdown();
        for row in [
            "| `model` |",
            "| `fluid.De` | number |",
            "| `physical.tau` |",
            "| `bubbles.lattice` | `\"2L1S\"` \\| `\"1L2S\"` or array of array of numbers |",
            "| `bubbles.centres` | array of array of numbers |",
            "| `bubbles.sizes` | `\"monodisperse\"` \\| `\"fractions\"` \\| `\"lognormal\"` \\| `\"file\"` |",
            "| `numerics.sampling` | table |",
            "`kind = \"log\"`",
            "| `numerics.sampling.t_first` | number |",
            "| `plot.logx` | boolean |",
        ] {
            assert!(md.contains(row), "{row} not in\n{md}");
        }
    }

    #[test]
    fn toml_infinities_become_strings() {
        let v: toml::Value = toml::from_str("a = inf\nb = [1, -inf]\nc = 2.5").unwrap();
        let j = toml_to_json(&v);
        assert_eq!(j["a"], "inf");
        assert_eq!(j["b"][1], "-inf");
        assert_eq!(j["c"], 2.5);
    }
}
