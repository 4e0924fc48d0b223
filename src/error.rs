//! The error every section's checks share: a setting refused, with the
//! field it names. Each subsystem's own errors live beside it
//! (`io::media::MediaError`, `io::recording::RecordingError`, ...).

/// Why a setting is refused: its field (with its section, as
/// `crowd.sessions`), and a message that names the value and what the
/// field may hold.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingError {
    /// The value is outside what the field may hold.
    #[error("{message}")]
    Invalid {
        /// The field, with its section.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The value asks for more than this machine can hold: the memory it
    /// needs, or a phase longer than a session may last.
    #[error("{message}")]
    TooLarge {
        /// The field, with its section.
        field: String,
        /// What it needs and what the machine has.
        message: String,
    },
}

impl SettingError {
    /// A value outside what `field` may hold.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> SettingError {
        SettingError::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A refusal of `field` from another check's error: the message is
    /// `context`, then the error and its causes, as `{:#}` of an error
    /// chain prints them.
    pub fn within(
        field: impl Into<String>,
        context: &str,
        error: &(dyn std::error::Error + 'static),
    ) -> SettingError {
        SettingError::invalid(field, format!("{context}: {}", chain_text(error)))
    }

    /// The field the refused value belongs to.
    pub fn field(&self) -> &str {
        match self {
            SettingError::Invalid { field, .. } | SettingError::TooLarge { field, .. } => field,
        }
    }
}

/// An error and its causes as one line, `outer: inner: innermost`, as
/// `{:#}` of an error chain prints them.
pub fn chain_text(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    text
}

/// The system's error among an error and its causes, if there is one.
pub fn io_cause<'a>(error: &'a (dyn std::error::Error + 'static)) -> Option<&'a std::io::Error> {
    let mut cause = Some(error);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return Some(io);
        }
        cause = c.source();
    }
    None
}

/// An error with its causes, from code whose failures are open-ended (an
/// experiment's run, the live view's server).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Returns a [`SettingError::Invalid`] for `field` from the function
/// (`refuse!("crowd.sessions", "field `crowd.sessions` = 0: ...")`).
macro_rules! refuse {
    ($field:expr, $($message:tt)+) => {
        return Err($crate::error::SettingError::invalid($field, format!($($message)+)).into())
    };
}
pub(crate) use refuse;
