//! Figure-level tests: every figure is well-formed SVG whatever the data.

use super::draw::LEGEND_MAX_CHARS;
use super::ticks::segments;
use super::*;

/// Minimal XML well-formedness check: tags balance and nest, attribute
/// values are quoted, and character data / attributes contain no raw `<`
/// and only known entities. Returns the names of all opened elements.
fn check_xml(doc: &str) -> Result<Vec<String>, String> {
    fn check_entities(s: &str) -> Result<(), String> {
        let mut rest = s;
        while let Some(i) = rest.find('&') {
            let tail = &rest[i..];
            let ok = ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                .iter()
                .any(|e| tail.starts_with(e));
            if !ok {
                return Err(format!("bad entity near {:?}", &tail[..tail.len().min(12)]));
            }
            rest = &tail[1..];
        }
        Ok(())
    }
    let mut stack: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    let mut rest = doc;
    let mut root_closed = false;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            if !rest.trim().is_empty() {
                return Err("text after root".into());
            }
            break;
        };
        let text = &rest[..lt];
        if stack.is_empty() && !text.trim().is_empty() {
            return Err(format!("text outside root: {text:?}"));
        }
        check_entities(text)?;
        rest = &rest[lt + 1..];
        // Find the end of the tag, skipping over quoted attribute values.
        let mut in_quote = false;
        let mut end = None;
        for (i, c) in rest.char_indices() {
            match c {
                '"' => in_quote = !in_quote,
                '<' if in_quote => return Err("raw < in attribute".into()),
                '<' => return Err("nested <".into()),
                '>' if !in_quote => {
                    end = Some(i);
                    break;
                }
                _ => {}
            }
        }
        let end = end.ok_or("unterminated tag")?;
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if root_closed {
            return Err("element after root".into());
        }
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or("close without open")?;
            if open != name.trim() {
                return Err(format!("</{name}> closes <{open}>"));
            }
            root_closed = stack.is_empty();
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name: String = body.chars().take_while(|c| !c.is_whitespace()).collect();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            return Err(format!("bad element name {name:?}"));
        }
        // Attributes: name="value" pairs.
        let mut attrs = body[name.len()..].trim();
        while !attrs.is_empty() {
            let eq = attrs.find('=').ok_or(format!("attr without = in <{name}>"))?;
            let after = attrs[eq + 1..].strip_prefix('"').ok_or("unquoted attr")?;
            let close = after.find('"').ok_or("unterminated attr")?;
            check_entities(&after[..close])?;
            attrs = after[close + 1..].trim_start();
        }
        seen.push(name.clone());
        if self_closing {
            if stack.is_empty() {
                root_closed = true;
            }
        } else {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed: {stack:?}"));
    }
    Ok(seen)
}

fn assert_valid_svg(svg: &str) -> Vec<String> {
    assert!(svg.starts_with("<svg"), "must start with <svg");
    assert!(svg.trim_end().ends_with("</svg>"), "must end with </svg>");
    for bad in ["NaN", "inf"] {
        assert!(!svg.contains(bad), "output contains {bad}");
    }
    match check_xml(svg) {
        Ok(seen) => seen,
        Err(e) => panic!("not well-formed: {e}\n{svg}"),
    }
}

fn svg(fig: &Figure) -> String {
    match fig.to_svg() {
        Ok(svg) => svg,
        Err(e) => panic!("figure not drawn: {e:?}"),
    }
}

/// Series `i`'s colour as plotters writes it.
fn stroke(i: usize) -> String {
    let (r, g, b) = PALETTE[i];
    format!("#{r:02X}{g:02X}{b:02X}")
}

/// How many `<element` tags are drawn in series 0's colour (the legend swatch included).
fn count_in_first_colour(svg: &str, element: &str) -> usize {
    let colour = stroke(0);
    svg.lines()
        .filter(|l| l.starts_with(&format!("<{element} ")) && l.contains(&colour))
        .count()
}

#[test]
fn non_finite_points_break_polyline() {
    let pts = vec![
        (0.0, 1.0),
        (1.0, f64::NAN),
        (2.0, 3.0),
        (3.0, 4.0),
        (f64::INFINITY, 1.0),
        (5.0, f64::NEG_INFINITY),
        (6.0, 2.0),
        (7.0, 2.5),
    ];
    let segs = segments(&pts, false);
    assert_eq!(
        segs,
        vec![
            vec![(0.0, 1.0)],
            vec![(2.0, 3.0), (3.0, 4.0)],
            vec![(6.0, 2.0), (7.0, 2.5)]
        ]
    );
    let svg = svg(&Figure::new("t").with_panel(Panel::new("p", "x", "y").with_series(Series::new("s", pts))));
    assert_valid_svg(&svg);
    // Two line pieces plus the legend swatch.
    assert_eq!(count_in_first_colour(&svg, "polyline"), 3);
    // The lone leading point is drawn as a marker, not lost.
    assert_eq!(count_in_first_colour(&svg, "circle"), 1);
}

#[test]
fn text_is_svg_text_and_escaped() {
    let nasty = r#"<script>&"</script>"#;
    let svg = svg(&Figure::new(nasty).with_panel(
        Panel::new(nasty, nasty, nasty)
            .with_series(Series::new(nasty, vec![(0.0, 0.0), (1.0, 1.0)]))
            .with_hline(HLine::new(0.5, nasty)),
    ));
    let seen = assert_valid_svg(&svg);
    assert!(!seen.iter().any(|n| n == "script"));
    assert!(!svg.contains("<script"));
    // Figure title, panel title, both axis labels, legend and reference line.
    let escaped = "&lt;script&gt;&amp;&quot;&lt;/script&gt;";
    assert_eq!(svg.matches(escaped).count(), 6, "{svg}");
    assert!(svg.contains(r#"font-family="sans-serif""#));
    let bell = svg_text_of(&Figure::new("bell\u{7}x\ty"));
    assert!(bell.contains("bellx\ty"));
}

fn svg_text_of(fig: &Figure) -> String {
    let s = svg(fig);
    assert_valid_svg(&s);
    s
}

#[test]
fn empty_figures_are_valid() {
    svg_text_of(&Figure::new(""));
    svg_text_of(&Figure::new("only title"));
    let svg = svg_text_of(
        &Figure::new("empty")
            .with_panel(Panel::new("", "", ""))
            .with_panel(Panel::new("no data", "x", "y").with_series(Series::new("e", vec![])))
            .with_panel(
                Panel::new("all skipped", "x", "y")
                    .log_y(true)
                    .with_series(Series::new("neg", vec![(0.0, -1.0), (1.0, 0.0), (2.0, f64::NAN)]))
                    .with_hline(HLine::new(-3.0, "invisible")),
            ),
    );
    assert!(svg.contains("(no data)"));
    assert!(!svg.contains("invisible"));
    assert!(svg.contains("1e0\n</text>") && svg.contains("1e1\n</text>"), "{svg}");
}

#[test]
fn constant_and_huge_data_are_valid() {
    let svg = svg_text_of(
        &Figure::new("edge")
            .with_size(10, 10)
            .with_panel(Panel::new("const", "x", "y").with_series(Series::new("c", vec![(1.0, 2.0), (1.0, 2.0)])))
            .with_panel(
                Panel::new("huge log", "x", "y")
                    .log_y(true)
                    .with_series(Series::new("h", (0..=40).map(|k| (k as f64, 10f64.powi(k))).collect()))
                    .with_hline(HLine::new(f64::MAX, "max")),
            )
            .with_panel(Panel::new("extreme lin", "x", "y").with_series(Series::new(
                "e",
                vec![(-f64::MAX, -f64::MAX), (f64::MAX, f64::MAX), (0.0, f64::MIN_POSITIVE)],
            ))),
    );
    // The hline at f64::MAX stretches the axis to ~1e308: still labelled.
    assert!(svg.contains("1e0\n</text>"), "{svg}");
}

#[test]
fn condition_numbers_past_1e30_on_a_log_axis() {
    let cn: Vec<(f64, f64)> = (0..=50)
        .map(|k| {
            (
                f64::from(k) * 0.1,
                if k == 20 {
                    f64::INFINITY
                } else {
                    10f64.powf(f64::from(k) * 0.7)
                },
            )
        })
        .collect();
    let svg = svg_text_of(
        &Figure::new("cn").with_panel(
            Panel::new("cond", "horizon [s]", "cond2(H)")
                .log_y(true)
                .with_series(Series::new("D, COP", cn))
                .with_hline(HLine::new(1.0 / f64::EPSILON, "1/eps")),
        ),
    );
    for label in ["1e0", "1e10", "1e20", "1e30", "1/eps"] {
        assert!(svg.contains(&format!("{label}\n</text>")), "{label} missing");
    }
    // The infinite value splits the curve in two.
    assert_eq!(count_in_first_colour(&svg, "polyline"), 3);
}

#[test]
fn constant_series_is_visible() {
    let svg = svg_text_of(
        &Figure::new("c").with_panel(Panel::new("p", "x", "y").with_series(Series::new("c", vec![(3.0, 2.0); 5]))),
    );
    assert_eq!(count_in_first_colour(&svg, "circle"), 1);
    // Only the legend swatch is a line.
    assert_eq!(count_in_first_colour(&svg, "polyline"), 1);
}

#[test]
fn narrow_figures_truncate_legend_labels() {
    let long = "x".repeat(100);
    let panel = Panel::new("p", "x", "y").with_series(Series::new(long, vec![(0.0, 0.0), (1.0, 1.0)]));
    let wide = svg_text_of(&Figure::new("w").with_panel(panel.clone()));
    assert!(
        wide.contains(&format!(">\n{}…\n<", "x".repeat(LEGEND_MAX_CHARS - 1))),
        "{wide}"
    );
    let narrow = svg_text_of(&Figure::new("n").with_size(300, 200).with_panel(panel));
    assert!(narrow.contains(&format!(">\n{}…\n<", "x".repeat(7))));
}

#[test]
fn many_series_legend_fits_and_styles_apply() {
    let mut panel = Panel::new("many", "x", "y").log_y(true);
    let styles = [
        LineStyle::Solid,
        LineStyle::Dashed,
        LineStyle::Dotted,
        LineStyle::Markers,
    ];
    for i in 0..60 {
        let pts = (1..20).map(|k| (k as f64, (k * (i + 1)) as f64)).collect();
        panel = panel.with_series(Series::new(format!("series {i}"), pts).styled(styles[i % 4]));
    }
    let svg = svg_text_of(&Figure::new("legend").with_panel(panel));
    assert!(svg.contains("more\n</text>"), "overflowing legend must be summarised");
    // Colours cycle through the palette.
    assert!((0..PALETTE.len()).all(|i| svg.contains(&stroke(i))));
}

#[test]
fn dashed_and_dotted_lines_are_broken_up() {
    let pts: Vec<(f64, f64)> = (0..=100).map(|k| (f64::from(k), f64::from(k))).collect();
    let panel = |style| {
        Figure::new("s").with_panel(Panel::new("p", "x", "y").with_series(Series::new("s", pts.clone()).styled(style)))
    };
    let solid = svg_text_of(&panel(LineStyle::Solid));
    let dashed = svg_text_of(&panel(LineStyle::Dashed));
    let dotted = svg_text_of(&panel(LineStyle::Dotted));
    assert_eq!(count_in_first_colour(&solid, "polyline"), 2);
    assert!(count_in_first_colour(&dashed, "polyline") > 20);
    assert!(count_in_first_colour(&dotted, "circle") > 20);
}

#[test]
fn checker_rejects_malformed() {
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg>a & b</svg>").is_err());
    assert!(check_xml(r#"<svg a="x<y"/>"#).is_err());
    assert!(check_xml("<svg></svg><svg></svg>").is_err());
    assert!(check_xml(r#"<svg a="1"><g/>t&amp;</svg>"#).is_ok());
}

#[test]
fn write_to_file() -> Result<(), PlotError> {
    let path = std::env::temp_dir().join(format!("plot_test_{}.svg", std::process::id()));
    let fig = Figure::new("w").with_panel(Panel::new("p", "x", "y"));
    fig.write(&path)?;
    let back = std::fs::read_to_string(&path)?;
    std::fs::remove_file(&path)?;
    assert_eq!(back, fig.to_svg()?);
    Ok(())
}
