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

    /// The same refusal with `prefix` before its message (`--shard 0/2:
    /// the shard holds ...`), of the same kind and field.
    pub(crate) fn prefixed(self, prefix: &str) -> SettingError {
        match self {
            SettingError::Invalid { field, message } => SettingError::Invalid {
                field,
                message: format!("{prefix}: {message}"),
            },
            SettingError::TooLarge { field, message } => SettingError::TooLarge {
                field,
                message: format!("{prefix}: {message}"),
            },
        }
    }

    /// The field the refused value belongs to.
    pub fn field(&self) -> &str {
        match self {
            SettingError::Invalid { field, .. } | SettingError::TooLarge { field, .. } => field,
        }
    }
}

/// A file or folder that cannot be read, created, written, moved or
/// removed: the path, what could not be done, and the system's error.
/// Every file format's error has it as its `Io` kind.
#[derive(Debug, thiserror::Error)]
#[error("{}: {what}", path.display())]
#[non_exhaustive]
pub struct PathError {
    /// The file or folder.
    pub path: std::path::PathBuf,
    /// What could not be done (`cannot create the output folder`).
    pub what: &'static str,
    /// The system's error.
    #[source]
    pub source: std::io::Error,
}

impl PathError {
    /// The error of `what` at `path`, for `map_err` on an I/O result.
    pub fn at(
        path: &std::path::Path,
        what: &'static str,
    ) -> impl FnOnce(std::io::Error) -> PathError {
        let path = path.to_owned();
        move |source| PathError { path, what, source }
    }
}

/// An error and its causes as one line, `outer: inner: innermost`, as
/// `{:#}` of an error chain prints them.
pub fn chain_text(error: &(dyn std::error::Error + 'static)) -> String {
    std::iter::successors(Some(error), |e| e.source())
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(": ")
}

/// The first of an error and its causes that is an `E`, if one is.
pub fn find_cause<'a, E: std::error::Error + 'static>(
    error: &'a (dyn std::error::Error + 'static),
) -> Option<&'a E> {
    std::iter::successors(Some(error), |e| e.source()).find_map(|e| e.downcast_ref::<E>())
}

/// The system's error among an error and its causes, if there is one.
pub fn io_cause<'a>(error: &'a (dyn std::error::Error + 'static)) -> Option<&'a std::io::Error> {
    find_cause(error)
}

/// An error with its causes, from code whose failures are open-ended (an
/// experiment's run, the live view's server).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// An experiment's error. What can fail in an experiment is open-ended (a
/// network's training, a session's fault, a file it writes, whatever a
/// registered experiment of another crate meets), so it carries any error
/// with its causes, as bevy's `BevyError` does for systems: `?` takes any
/// error into it. [`ExperimentError::io_error`] finds the system's error
/// among the causes and [`ExperimentError::downcast_ref`] a typed one.
/// It prints as its whole chain, `outer: inner: innermost`.
pub struct ExperimentError {
    error: BoxError,
}

impl<E> From<E> for ExperimentError
where
    BoxError: From<E>,
{
    fn from(error: E) -> ExperimentError {
        ExperimentError {
            error: BoxError::from(error),
        }
    }
}

impl ExperimentError {
    /// The system's error among the causes, where the experiment failed
    /// on a file.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        io_cause(self.error.as_ref())
    }

    /// The first cause (the error itself included) of type `E`.
    pub fn downcast_ref<E: std::error::Error + 'static>(&self) -> Option<&E> {
        find_cause(self.error.as_ref())
    }

    /// The error with its causes.
    pub fn into_boxed(self) -> BoxError {
        self.error
    }

    /// As an `anyhow` error with the same chain, for the crate's own code
    /// that adds context to it.
    pub(crate) fn into_anyhow(self) -> anyhow::Error {
        anyhow::Error::from_boxed(self.error)
    }
}

impl std::fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&chain_text(self.error.as_ref()))
    }
}

impl std::fmt::Debug for ExperimentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&chain_text(self.error.as_ref()))
    }
}

/// Returns a [`SettingError::Invalid`] for `field` from the function
/// (`refuse!("crowd.sessions", "field `crowd.sessions` = 0: ...")`).
macro_rules! refuse {
    ($field:expr, $($message:tt)+) => {
        return Err($crate::error::SettingError::invalid($field, format!($($message)+)).into())
    };
}
pub(crate) use refuse;

/// The chain's text, the system's error found among the causes, a
/// refusal's field.
#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read the joint limits")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn a_chain_reads_as_one_line_with_the_system_error_found() {
        let e = Outer(std::io::Error::new(std::io::ErrorKind::NotFound, "gone"));
        assert_eq!(chain_text(&e), "cannot read the joint limits: gone");
        assert_eq!(
            io_cause(&e).map(std::io::Error::kind),
            Some(std::io::ErrorKind::NotFound)
        );
        let plain = SettingError::invalid("a.b", "field `a.b` = 0");
        assert!(io_cause(&plain).is_none());
    }

    #[test]
    fn a_refusal_names_its_field_and_keeps_the_causes_in_its_message() {
        fn check(v: usize) -> Result<(), SettingError> {
            if v == 0 {
                refuse!(
                    "crowd.sessions",
                    "field `crowd.sessions` = {v}: must be at least 1"
                );
            }
            Ok(())
        }
        let e = check(0).expect_err("refused");
        assert_eq!(e.field(), "crowd.sessions");
        assert_eq!(
            e.to_string(),
            "field `crowd.sessions` = 0: must be at least 1"
        );
        assert!(check(1).is_ok());
        let inner = Outer(std::io::Error::other("denied"));
        let e = SettingError::within("nico.limits", "field `nico.limits`", &inner);
        assert_eq!(e.field(), "nico.limits");
        assert_eq!(
            e.to_string(),
            "field `nico.limits`: cannot read the joint limits: denied"
        );
    }

    #[test]
    fn an_experiments_error_takes_any_error_and_finds_its_causes() {
        fn read() -> Result<(), ExperimentError> {
            Err(Outer(std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                "denied",
            )))?;
            Ok(())
        }
        let e = read().expect_err("fails");
        assert_eq!(e.to_string(), "cannot read the joint limits: denied");
        assert_eq!(
            e.io_error().map(std::io::Error::kind),
            Some(std::io::ErrorKind::PermissionDenied)
        );
        assert!(e.downcast_ref::<Outer>().is_some());
        // An anyhow error keeps its context chain.
        let with_context = ExperimentError::from(
            anyhow::Error::new(Outer(std::io::Error::other("gone"))).context("the study"),
        );
        assert_eq!(
            with_context.to_string(),
            "the study: cannot read the joint limits: gone"
        );
        assert!(with_context.downcast_ref::<Outer>().is_some());
        let back = with_context.into_anyhow();
        assert_eq!(
            format!("{back:#}"),
            "the study: cannot read the joint limits: gone"
        );
        // A message alone has no cause.
        let plain = ExperimentError::from("field `count.to` = 0");
        assert!(plain.io_error().is_none());
        assert_eq!(format!("{plain:?}"), "field `count.to` = 0");
    }
}
