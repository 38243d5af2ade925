//! Where in an experiment file an error is, and how it is said: the line of a key (bare, dotted,
//! quoted in a `[[case]]` or `[sweep]` table, or inside an inline table), TOML parser errors on
//! one line, and deserialiser messages in the file's terms rather than the program's types.

/// Line (1-based) of the first `key =` in `text`, for error messages.
pub fn line_of(text: &str, key: &str) -> usize {
    let bare = key.rsplit('.').next().unwrap_or(key);
    let starts = text.lines().position(|l| {
        let t = l.trim_start().trim_start_matches('"');
        t.starts_with(key)
            || t.starts_with(bare) && t[bare.len()..].trim_start().starts_with(['=', '"'])
    });
    // Inside an inline table (`pupil = { shape = "vlt", spider_width_m = … }`): the innermost
    // part of the key written as `part =` anywhere on a line.
    let inline = || {
        key.rsplit('.').find_map(|part| {
            text.lines().position(|l| {
                l.match_indices(part).any(|(i, _)| {
                    let before = l[..i].chars().next_back();
                    before.is_none_or(|c| !c.is_alphanumeric() && c != '_')
                        && l[i + part.len()..].trim_start().starts_with('=')
                })
            })
        })
    };
    // A quoted dotted key in a `[[case]]` or `[sweep]` table: `set = { "loop.gain" = 1.2 }`.
    let quoted = || {
        let q = format!("\"{key}\"");
        text.lines().position(|l| l.contains(&q))
    };
    starts.or_else(quoted).or_else(inline).map_or(0, |i| i + 1)
}

/// A TOML parser error as one line, `line L, column C: message` (the parser's own diagnostic spans
/// several lines, with the source line and a caret).
pub fn toml_error_line(text: &str, e: &toml::de::Error) -> String {
    let message = plain_message(e.message().trim());
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            let source: String = text
                .lines()
                .nth(line - 1)
                .unwrap_or("")
                .trim()
                .chars()
                .take(80)
                .collect();
            format!("line {line}, column {col}: {message} (in `{source}`)")
        }
        None => message,
    }
}

/// A deserialiser's message in the file's terms, not the program's: the pupil is a table with a
/// `shape`, the extension a method name or a table with a `method`.
pub fn plain_message(message: &str) -> String {
    if message.contains("PupilShape") {
        return "expected a table such as `pupil = { shape = \"vlt\" }` (shapes: circle, vlt, elt, \
                elt-mini, file)"
            .into();
    }
    if message.contains("enum Extension") {
        return "expected a method name (`\"none\"`, `\"hudgin\"`, `\"edge\"`, `\"gerchberg\"`) or a \
                table such as `{ method = \"gerchberg\", iterations = 2 }`"
            .into();
    }
    message.to_string()
}

/// The line and message for a file written before `[system]` was split (a clear migration hint
/// instead of "unknown field").
pub fn legacy_system_hint(text: &str) -> Option<(usize, &'static str)> {
    let table: toml::Table = toml::from_str(text).ok()?;
    table.contains_key("system").then(|| {
        (
            line_of(text, "[system]"),
            "the [system] table was split into [telescope] (diameter_m, pupil), [wfs] \
             (n_lenslets, pixels_per_lenslet, min_illumination, band, detector_pixels, \
             read_noise_e, noise, threshold_e, throughput, kind), [source] (magnitude) and \
             [science] (band, psf_pad); frame_rate_hz moved to [loop] (see README)",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_of_finds_dotted_and_bare_keys() {
        let text =
            "name = \"x\"\n[atmosphere]\nr0_m = 1\n[sweep]\n\"reconstructor.window\" = [1]\n";
        assert_eq!(line_of(text, "atmosphere.r0_m"), 3);
        assert_eq!(line_of(text, "reconstructor.window"), 5);
        assert_eq!(line_of(text, "nowhere"), 0);
        let inline =
            "name = \"x\"\n[telescope]\npupil = { shape = \"vlt\", spider_width_m = -1 }\n";
        assert_eq!(line_of(inline, "telescope.pupil.spider_width_m"), 3);
        assert_eq!(line_of(inline, "telescope.pupil.rotation_deg"), 3);
        let case = "name = \"x\"\n[[case]]\nlabel = \"a\"\nset = { \"loop.gain\" = 1.2 }\n";
        assert_eq!(line_of(case, "loop.gain"), 4);
    }
}
