//! The page's access token: 128 random bits from the OS, required on every route that shows or
//! moves the robot.

use rand::TryRngCore;
use rand::rngs::OsRng;

/// A 32-hex-character token.
#[derive(Clone)]
pub struct Token(String);

impl Token {
    /// A fresh token from the OS RNG (an error only when the OS has no entropy to give).
    pub fn random() -> Result<Self, rand::rand_core::OsError> {
        let mut bytes = [0u8; 16];
        OsRng.try_fill_bytes(&mut bytes)?;
        Ok(Self(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// The token as it goes into the URL.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is the token. Compares every byte, so the time taken does not tell an
    /// attacker how many leading characters were right.
    pub fn matches(&self, given: Option<&str>) -> bool {
        let Some(given) = given else { return false };
        let (a, b) = (self.0.as_bytes(), given.as_bytes());
        a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
    }
}

/// Never printed by accident (logs print peers, not tokens).
impl core::fmt::Debug for Token {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Token(..)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_32_hex_characters_differ_and_match_only_themselves() {
        let a = Token::random().expect("OS RNG");
        let b = Token::random().expect("OS RNG");
        assert_eq!(a.as_str().len(), 32);
        assert!(a.as_str().chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a.as_str(), b.as_str());
        assert!(a.matches(Some(a.as_str())));
        assert!(!a.matches(Some(b.as_str())));
        assert!(!a.matches(Some(&a.as_str()[..31])));
        assert!(!a.matches(None));
    }
}
