//! Share links: a page's settings stored under a short code (content-addressed: the same
//! settings give the same code).

use super::{now, StoreError};
use rusqlite::{params, Connection, OptionalExtension};

/// Store `body` (a link's JSON) under a code made from it, or find it already stored; the code.
pub fn insert(c: &mut Connection, client: &super::Writer, body: &str) -> Result<String, StoreError> {
    let tx = c.transaction()?;
    let mut salt = 0u64;
    let code = loop {
        let code = code_of(body, salt);
        let found = get(&tx, &code)?;
        match found {
            Some(stored) if stored == body => {
                tx.commit()?;
                return Ok(code);
            }
            // Another body under the same code (a hash collision): the next salt.
            Some(_) => salt += 1,
            None => break code,
        }
    };
    super::quota::check(&tx, &client.id, (code.len() + body.len()) as i64, client.quota)?;
    tx.execute(
        "INSERT INTO links (code, body, client, created_at) VALUES (?1, ?2, ?3, ?4)",
        params![code, body, client.id, now()],
    )?;
    tx.commit()?;
    Ok(code)
}

/// The link stored under `code` (None: no such link).
pub fn get(c: &Connection, code: &str) -> Result<Option<String>, StoreError> {
    Ok(c.prepare_cached("SELECT body FROM links WHERE code = ?1")?.query_row(params![code], |r| r.get(0)).optional()?)
}

/// Ten base-62 characters from a 64-bit FNV-1a hash of the body and a salt: short enough to
/// read out, and the same settings always give the same link.
fn code_of(body: &str, salt: u64) -> String {
    const ALPHABET: &[u8; 62] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz";
    let mut h = super::fnv1a(body.bytes().chain(salt.to_le_bytes()));
    (0..10)
        .map(|_| {
            let c = ALPHABET[(h % 62) as usize] as char;
            h /= 62;
            c
        })
        .collect()
}

/// Whether `code` can be a link's (ten base-62 characters).
pub fn is_code(code: &str) -> bool {
    code.len() == 10 && code.bytes().all(|b| b.is_ascii_alphanumeric())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_code_is_ten_characters_and_follows_the_body() {
        let a = code_of("{\"preset\":\"case1\"}", 0);
        assert!(is_code(&a), "{a}");
        assert_eq!(a, code_of("{\"preset\":\"case1\"}", 0));
        assert_ne!(a, code_of("{\"preset\":\"case2\"}", 0));
        assert_ne!(a, code_of("{\"preset\":\"case1\"}", 1));
        assert!(!is_code("abc") && !is_code("abcdefghi!") && !is_code("../etc/pas"));
    }
}
