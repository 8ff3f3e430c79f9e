//! A small XML scanner that keeps byte offsets, for editing a file in place.
//!
//! It reads what the iCub's `yarprobotinterface` reads (YARP parses its XML with TinyXML,
//! which is lenient): `--` inside a comment, a `<!DOCTYPE …>` with an external id, the
//! `xi:` prefix without checking its namespace. It still refuses what no XML reader accepts:
//! an unterminated tag, comment or string, an end tag that closes the wrong element, an
//! element never closed. It decodes nothing (no entities): callers read the raw text and
//! refuse what they do not understand.

use std::ops::Range;

/// What the scanner found, in document order. Ranges are byte offsets into the input.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Item<'a> {
    /// `<name a="v" …>` (or `<name …/>` when `empty`).
    Open {
        name: &'a str,
        attrs: Vec<(&'a str, &'a str)>,
        empty: bool,
    },
    /// `</name>`.
    Close { name: &'a str },
    /// Character data between markup.
    Text { range: Range<usize> },
    /// `<![CDATA[…]]>`: text the scanner does not split into values.
    Cdata,
}

/// One item and where its markup starts.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Event<'a> {
    pub item: Item<'a>,
    pub at: usize,
}

/// Why the text is not XML: the 1-based line and what is wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ScanError {
    pub line: usize,
    pub reason: String,
}

/// The 1-based line of byte offset `at`.
pub(crate) fn line_of(text: &str, at: usize) -> usize {
    1 + text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// Scans the whole text; checks that every element is closed by its own end tag.
pub(crate) fn scan(text: &str) -> Result<Vec<Event<'_>>, ScanError> {
    let mut s = Scanner { text, pos: 0 };
    let mut events = Vec::new();
    let mut open: Vec<(&str, usize)> = Vec::new();
    while s.pos < text.len() {
        let at = s.pos;
        let item = s.next_item()?;
        match &item {
            Some(Item::Open {
                name, empty: false, ..
            }) => open.push((name, at)),
            Some(Item::Close { name }) => match open.pop() {
                Some((o, _)) if o == *name => {}
                Some((o, o_at)) => {
                    return Err(s.error_at(
                        at,
                        format!(
                            "</{name}> closes <{o}> opened on line {}",
                            line_of(text, o_at)
                        ),
                    ));
                }
                None => return Err(s.error_at(at, format!("</{name}> closes nothing"))),
            },
            _ => {}
        }
        if let Some(item) = item {
            events.push(Event { item, at });
        }
    }
    if let Some((name, at)) = open.pop() {
        return Err(s.error_at(at, format!("<{name}> is never closed")));
    }
    Ok(events)
}

/// Whitespace-separated tokens of `text[range]`, as absolute byte ranges.
pub(crate) fn tokens(text: &str, range: Range<usize>) -> impl Iterator<Item = Range<usize>> + '_ {
    let base = range.start;
    let s = &text[range];
    let mut out = Vec::new();
    let mut start = None;
    for (i, b) in s.bytes().enumerate() {
        match (b.is_ascii_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(st)) => {
                out.push(base + st..base + i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(st) = start {
        out.push(base + st..base + s.len());
    }
    out.into_iter()
}

struct Scanner<'a> {
    text: &'a str,
    pos: usize,
}

impl<'a> Scanner<'a> {
    fn error_at(&self, at: usize, reason: impl Into<String>) -> ScanError {
        ScanError {
            line: line_of(self.text, at),
            reason: reason.into(),
        }
    }

    fn rest(&self) -> &'a str {
        &self.text[self.pos..]
    }

    /// Moves past `end`, searched from the current position; `what` names the construct.
    fn skip_past(&mut self, end: &str, start: usize, what: &str) -> Result<(), ScanError> {
        match self.rest().find(end) {
            Some(i) => {
                self.pos += i + end.len();
                Ok(())
            }
            None => Err(self.error_at(start, format!("{what} is never terminated"))),
        }
    }

    /// The next item; `None` for markup that carries nothing (comments, declarations).
    fn next_item(&mut self) -> Result<Option<Item<'a>>, ScanError> {
        let start = self.pos;
        let rest = self.rest();
        if !rest.starts_with('<') {
            let len = rest.find('<').unwrap_or(rest.len());
            self.pos += len;
            return Ok(Some(Item::Text {
                range: start..start + len,
            }));
        }
        if rest.starts_with("<!--") {
            self.pos += 4;
            self.skip_past("-->", start, "a comment")?;
            Ok(None)
        } else if rest.starts_with("<![CDATA[") {
            self.pos += 9;
            self.skip_past("]]>", start, "a CDATA section")?;
            Ok(Some(Item::Cdata))
        } else if rest.starts_with("<?") {
            self.pos += 2;
            self.skip_past("?>", start, "a processing instruction")?;
            Ok(None)
        } else if rest.starts_with("<!") {
            self.declaration(start)?;
            Ok(None)
        } else if rest.starts_with("</") {
            self.pos += 2;
            let name = self.name(start)?;
            self.skip_space();
            if !self.rest().starts_with('>') {
                return Err(
                    self.error_at(start, format!("the end tag </{name} is not closed by '>'"))
                );
            }
            self.pos += 1;
            Ok(Some(Item::Close { name }))
        } else {
            self.pos += 1;
            self.start_tag(start).map(Some)
        }
    }

    /// `<!DOCTYPE …>` and the like: up to the `>` outside quotes and an internal `[…]`.
    fn declaration(&mut self, start: usize) -> Result<(), ScanError> {
        let bytes = self.text.as_bytes();
        let mut i = self.pos + 2;
        let mut quote: Option<u8> = None;
        let mut depth = 0usize;
        while i < bytes.len() {
            let b = bytes[i];
            match quote {
                Some(q) if b == q => quote = None,
                Some(_) => {}
                None => match b {
                    b'"' | b'\'' => quote = Some(b),
                    b'[' => depth += 1,
                    b']' => depth = depth.saturating_sub(1),
                    b'>' if depth == 0 => {
                        self.pos = i + 1;
                        return Ok(());
                    }
                    _ => {}
                },
            }
            i += 1;
        }
        Err(self.error_at(start, "a <!…> declaration is never terminated"))
    }

    fn skip_space(&mut self) {
        let n = self
            .rest()
            .bytes()
            .take_while(|b| b.is_ascii_whitespace())
            .count();
        self.pos += n;
    }

    /// An element or attribute name (anything up to space, `=`, `/`, `>`).
    fn name(&mut self, tag_start: usize) -> Result<&'a str, ScanError> {
        let rest = self.rest();
        let len = rest
            .find(|c: char| {
                c.is_ascii_whitespace() || matches!(c, '=' | '/' | '>' | '<' | '"' | '\'')
            })
            .unwrap_or(rest.len());
        if len == 0 {
            return Err(self.error_at(tag_start, "a tag without a name"));
        }
        self.pos += len;
        Ok(&rest[..len])
    }

    fn start_tag(&mut self, start: usize) -> Result<Item<'a>, ScanError> {
        let name = self.name(start)?;
        let mut attrs = Vec::new();
        loop {
            self.skip_space();
            let rest = self.rest();
            if rest.is_empty() {
                return Err(self.error_at(start, format!("the tag <{name} is never closed by '>'")));
            }
            if rest.starts_with("/>") {
                self.pos += 2;
                return Ok(Item::Open {
                    name,
                    attrs,
                    empty: true,
                });
            }
            if rest.starts_with('>') {
                self.pos += 1;
                return Ok(Item::Open {
                    name,
                    attrs,
                    empty: false,
                });
            }
            let key = self.name(start)?;
            self.skip_space();
            if !self.rest().starts_with('=') {
                return Err(
                    self.error_at(start, format!("attribute {key} of <{name}> has no value"))
                );
            }
            self.pos += 1;
            self.skip_space();
            let rest = self.rest();
            let Some(q) = rest.chars().next().filter(|c| *c == '"' || *c == '\'') else {
                return Err(
                    self.error_at(start, format!("attribute {key} of <{name}> is not quoted"))
                );
            };
            let Some(len) = rest[1..].find(q) else {
                return Err(self.error_at(
                    start,
                    format!("the value of attribute {key} of <{name}> is never closed"),
                ));
            };
            attrs.push((key, &rest[1..1 + len]));
            self.pos += len + 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(text: &str) -> Vec<String> {
        scan(text)
            .unwrap()
            .into_iter()
            .filter_map(|e| match e.item {
                Item::Open { name, .. } => Some(format!("<{name}")),
                Item::Close { name } => Some(format!("</{name}")),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn reads_what_tinyxml_reads() {
        let text = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n\
            <!DOCTYPE devices PUBLIC \"-//YARP//DTD yarprobotinterface 3.0//EN\" \"http://www.yarp.it/DTD/yarprobotinterfaceV3.0.dtd\">\n\
            <!-- a comment -- with dashes --->\n\
            <device xmlns:xi=\"http://www.w3.org/2001/XInclude\" name='d' type=\"x\">\n\
            <xi:include href=\"../general.xml\" />\n\
            <param name=\"a\">\t1 2 </param>\n\
            </device>\n";
        assert_eq!(
            names(text),
            ["<device", "<xi:include", "<param", "</param", "</device"]
        );
        let events = scan(text).unwrap();
        let Item::Open { attrs, .. } = &events
            .iter()
            .find(|e| matches!(e.item, Item::Open { name: "device", .. }))
            .unwrap()
            .item
        else {
            unreachable!()
        };
        assert_eq!(attrs[1], ("name", "d"));
        assert_eq!(attrs[2], ("type", "x"));
    }

    #[test]
    fn text_ranges_are_byte_exact() {
        let text = "<a>\t1.5 -2</a>";
        let events = scan(text).unwrap();
        let Item::Text { range } = &events[1].item else {
            panic!("{events:?}")
        };
        assert_eq!(&text[range.clone()], "\t1.5 -2");
    }

    #[test]
    fn refuses_broken_markup_with_its_line() {
        let cases = [
            ("<a>\n<b></a>", 2, "closes <b>"),
            ("<a>\n<b>\n", 2, "never closed"),
            ("<a>\n<!-- open\n</a>", 2, "comment is never terminated"),
            ("<a name=\"x>\n</a>", 1, "never closed"),
            ("<a name=x></a>", 1, "not quoted"),
            ("</a>", 1, "closes nothing"),
            ("<a\n", 1, "never closed by '>'"),
        ];
        for (text, line, what) in cases {
            let e = scan(text).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e:?}");
            assert!(e.reason.contains(what), "{text:?}: {e:?}");
        }
    }

    #[test]
    fn lines_count_from_one() {
        assert_eq!(line_of("a\nb\nc", 0), 1);
        assert_eq!(line_of("a\nb\nc", 2), 2);
        assert_eq!(line_of("a\nb\nc", 4), 3);
    }
}
