//! Message framing of the Niryo TCP protocol: a 2-byte little-endian unsigned
//! length (`struct '@H'` on x86/ARM), then that many bytes of UTF-8 JSON.
//! Both directions use it; a reply may be followed by `payload_size` raw bytes.

use std::io::{Read, Write};

use crate::NiryoError;

/// The largest JSON message the 2-byte length can describe.
pub const MAX_MESSAGE_BYTES: usize = u16::MAX as usize;

/// Writes one framed JSON message.
pub fn write_message(stream: &mut impl Write, json: &serde_json::Value) -> Result<(), NiryoError> {
    let text = serde_json::to_string(json).map_err(|e| NiryoError::Malformed(e.to_string()))?;
    let len = u16::try_from(text.len()).map_err(|_| NiryoError::TooLong(text.len()))?;
    let mut buf = Vec::with_capacity(2 + text.len());
    buf.extend_from_slice(&len.to_le_bytes());
    buf.extend_from_slice(text.as_bytes());
    stream.write_all(&buf)?;
    stream.flush()?;
    Ok(())
}

/// Reads one framed message and parses it as JSON. Returns `Ok(None)` on a
/// clean end of stream before the length prefix.
pub fn read_message(stream: &mut impl Read) -> Result<Option<serde_json::Value>, NiryoError> {
    let mut len_bytes = [0u8; 2];
    match stream.read_exact(&mut len_bytes) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e.into()),
    }
    let len = u16::from_le_bytes(len_bytes) as usize;
    let mut body = vec![0u8; len];
    stream.read_exact(&mut body)?;
    let text = std::str::from_utf8(&body).map_err(|e| NiryoError::Malformed(e.to_string()))?;
    let value = parse_lenient(text)?;
    Ok(Some(value))
}

/// Parses a message body. pyniryo sends JSON; the robot's server evaluates it
/// with Python's `ast.literal_eval`, so Python literals (`True`, `None`,
/// single-quoted strings) are accepted here too when the text is not JSON.
fn parse_lenient(text: &str) -> Result<serde_json::Value, NiryoError> {
    serde_json::from_str(text).or_else(|json_err| {
        let converted = python_literal_to_json(text);
        serde_json::from_str(&converted)
            .map_err(|_| NiryoError::Malformed(format!("not JSON ({json_err}): {}", preview(text))))
    })
}

/// Rewrites the Python literal subset (`'str'`, `True`, `False`, `None`) into JSON.
fn python_literal_to_json(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let mut word = String::new();
    let flush_word = |word: &mut String, out: &mut String| {
        match word.as_str() {
            "True" => out.push_str("true"),
            "False" => out.push_str("false"),
            "None" => out.push_str("null"),
            w => out.push_str(w),
        }
        word.clear();
    };
    while let Some(c) = chars.next() {
        if c == '\'' || c == '"' {
            flush_word(&mut word, &mut out);
            let quote = c;
            out.push('"');
            while let Some(d) = chars.next() {
                if d == '\\' {
                    if let Some(e) = chars.next() {
                        out.push('\\');
                        out.push(e);
                    }
                } else if d == quote {
                    break;
                } else if d == '"' {
                    out.push_str("\\\"");
                } else {
                    out.push(d);
                }
            }
            out.push('"');
        } else if c.is_alphanumeric() || c == '_' || c == '.' || c == '-' || c == '+' {
            word.push(c);
        } else {
            flush_word(&mut word, &mut out);
            out.push(c);
        }
    }
    flush_word(&mut word, &mut out);
    out
}

fn preview(text: &str) -> String {
    text.chars().take(80).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_has_little_endian_length_prefix() {
        let mut buf = Vec::new();
        let msg = serde_json::json!({"command": "GET_JOINTS", "param_list": []});
        write_message(&mut buf, &msg).expect("write");
        let len = u16::from_le_bytes([buf[0], buf[1]]) as usize;
        assert_eq!(len, buf.len() - 2);
        let back = read_message(&mut buf.as_slice())
            .expect("read")
            .expect("some");
        assert_eq!(back, msg);
    }

    #[test]
    fn python_literals_are_accepted() {
        let v =
            parse_lenient("{'status': 'OK', 'list_ret_param': [True, None, 1.5]}").expect("parse");
        assert_eq!(v["status"], "OK");
        assert_eq!(v["list_ret_param"][0], true);
        assert!(v["list_ret_param"][1].is_null());
    }

    #[test]
    fn clean_eof_is_none_and_truncation_is_error() {
        assert!(read_message(&mut [].as_slice()).expect("eof").is_none());
        assert!(read_message(&mut [5u8, 0, b'{'].as_slice()).is_err());
    }
}
