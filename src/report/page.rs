//! One page writer: every report page's head and shared style ([`head`]), its end
//! with the render check the browser test reads ([`foot`]), and `esc`. The fit's
//! report.html and posterior.html are written between the two; compare.html,
//! plan.html and the sensitivity study's summary.html come from their markdown
//! through [`markdown_page`], so the three say the same as their .md files.
//!
//! The markdown is the subset the reports write: `#`/`##`/`###` headings, pipe
//! tables (a row of dashes ends the header), `![alt](src)` pictures, `> ` quotes,
//! paragraphs, `**bold**` and `` `code` `` inline, and `<br>` (a line break inside a
//! table cell, as the index's markdown writes it).

use crate::format::esc;
use std::fmt::Write as _;

/// The style every report page shares (`.warn`: a fit's or run's warnings).
pub const STYLE: &str = "body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em}table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;vertical-align:top;text-align:left}img{max-width:100%;border:1px solid #eee}figure{margin:1em 0}blockquote{background:#fff8e0;margin:0;padding:4px 1em}.warn{background:#fff3cd;border:1px solid #e0b400;padding:0.5em 1em;margin:1em 0}";

/// The last lines of every HTML report: after the page has loaded, its own script
/// counts the pictures, those with no rendered size and the tables into
/// `#render-check`, which `tests/browser/check-index.sh` reads in headless Chromium
/// (the paragraph is `hidden`: in the DOM, not on the page).
pub const RENDER_CHECK: &str = "<p id=\"render-check\" hidden>(pictures not checked: scripts are off)</p>\n<script>window.addEventListener('load',function(){var i=Array.prototype.slice.call(document.images);var z=i.filter(function(x){var r=x.getBoundingClientRect();return !(x.naturalWidth>0&&r.width>0&&r.height>0);});var t=document.getElementsByTagName('table').length;document.getElementById('render-check').textContent='images='+i.length+' zero='+z.length+' tables='+t;});</script>\n";

/// A page's start: doctype, title (escaped), the shared style, `<body>`.
pub fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>{STYLE}</style></head><body>\n",
        esc(title)
    )
}

/// A page's end: the render check, then the closing tags.
pub fn foot() -> String {
    format!("{RENDER_CHECK}</body></html>\n")
}

/// Escaped text with `**bold**` as <b>, `` `code` `` as <code> and `<br>` kept as
/// a line break (the only tag markdown text may hold).
pub fn inline(s: &str) -> String {
    let mut out = String::new();
    let escaped = esc(s).replace("&lt;br&gt;", "<br>");
    for (i, part) in escaped.split("**").enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<b>{part}</b>");
        } else {
            for (j, p) in part.split('`').enumerate() {
                if j % 2 == 1 {
                    let _ = write!(out, "<code>{p}</code>");
                } else {
                    out.push_str(p);
                }
            }
        }
    }
    out
}

/// The page titled `title` holding `md` as HTML, then `footer` (raw HTML, e.g.
/// links to the files), then the render check.
pub fn markdown_page(title: &str, md: &str, footer: &str) -> String {
    let mut html = head(title);
    let mut in_table = false;
    for line in md.lines() {
        let t = line.trim();
        if t.starts_with('|') {
            let cells: Vec<&str> = t.trim_matches('|').split('|').map(str::trim).collect();
            if cells.iter().all(|c| c.chars().all(|ch| ch == '-')) {
                continue;
            }
            let tag = if in_table { "td" } else { "th" };
            if !in_table {
                html.push_str("<table>\n");
                in_table = true;
            }
            html.push_str("<tr>");
            for cell in cells {
                let _ = write!(html, "<{tag}>{}</{tag}>", inline(cell));
            }
            html.push_str("</tr>\n");
            continue;
        }
        if in_table {
            html.push_str("</table>\n");
            in_table = false;
        }
        if t.is_empty() {
            continue;
        }
        if let Some(h) = t.strip_prefix("### ") {
            let _ = writeln!(html, "<h3>{}</h3>", inline(h));
        } else if let Some(h) = t.strip_prefix("## ") {
            let _ = writeln!(html, "<h2>{}</h2>", inline(h));
        } else if let Some(h) = t.strip_prefix("# ") {
            let _ = writeln!(html, "<h1>{}</h1>", inline(h));
        } else if let Some(q) = t.strip_prefix("> ") {
            let _ = writeln!(html, "<blockquote>{}</blockquote>", inline(q));
        } else if let Some(rest) = t.strip_prefix("![") {
            let (alt, src) = rest.split_once("](").unwrap_or((rest, ""));
            let src = src.trim_end_matches(')');
            let _ = writeln!(
                html,
                "<p><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a></p>",
                esc(src),
                esc(alt)
            );
        } else {
            let _ = writeln!(html, "<p>{}</p>", inline(t));
        }
    }
    if in_table {
        html.push_str("</table>\n");
    }
    html.push_str(footer);
    html.push_str(&foot());
    html
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_becomes_the_same_content_in_html() {
        let md = "# T\n\n| a | b |\n|---|---|\n| 1 | **2**<br>x<y |\n\n![p](x.svg)\n\n> note `k`\n";
        let h = markdown_page("t<", md, "");
        assert!(h.contains("<title>t&lt;</title>"));
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains(
            "<tr><th>a</th><th>b</th></tr>\n<tr><td>1</td><td><b>2</b><br>x&lt;y</td></tr>"
        ));
        assert!(h.contains("<img src=\"x.svg\" alt=\"p\">"));
        assert!(h.contains("<blockquote>note <code>k</code></blockquote>"));
        assert!(h.contains("id=\"render-check\" hidden"));
    }
}
