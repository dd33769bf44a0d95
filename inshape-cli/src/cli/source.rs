//! Where a shaper comes from: a spec file or a built-in family (shared by
//! `design`, `check`-free commands such as `plot`).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use inshape::builtin::{self, BuiltinRequest, Family, PublishedFit};
use inshape::spec::Spec;
use inshape::{design_with, Design, Error, RunOptions};

use super::args;

/// Which fit to use instead of the exact built-in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FitArg {
    /// Table 1 of the paper (ei2, ei3 at V = 5 %).
    Paper,
}

// A spec file or `--builtin NAME` with its parameters. (Not a doc comment:
// clap would make it the about line of every command that flattens it.)
#[derive(Debug, Args)]
pub struct SourceArgs {
    /// The spec file (TOML, see docs/spec.md).
    #[arg(required_unless_present = "builtin", conflicts_with = "builtin")]
    pub spec: Option<PathBuf>,
    /// A built-in family instead of a spec: zv, zvd, zvdd, zvddd, mzv, ei, ei2, ei3.
    #[arg(long, value_name = "NAME")]
    pub builtin: Option<String>,
    /// Mode frequency in Hz (built-ins).
    #[arg(long, value_name = "HZ", requires = "builtin", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Mode damping ratio (built-ins; default 0).
    #[arg(long, value_name = "Z", requires = "builtin", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub damping: Option<f64>,
    /// Vibration limit V of the EI family (default 0.05).
    #[arg(long, value_name = "V", requires = "builtin", value_parser = args::finite,
        allow_negative_numbers = true)]
    pub limit: Option<f64>,
    /// Number of humps for `--builtin ei`.
    #[arg(long, value_name = "N", requires = "builtin")]
    pub humps: Option<u32>,
    /// Use a published fit instead of the exact shaper.
    #[arg(long, value_enum, requires = "builtin")]
    pub fit: Option<FitArg>,
}

/// A design and, for a spec file, the spec it came from.
pub struct Sourced {
    /// The design, or the uncertified design inside `Err(NotCertified)`
    /// ([`Design::certified`]: the command line's exit status 1).
    pub result: Result<Design, Error>,
    /// The spec (a built-in's own spec for `--builtin`), when it could be read.
    pub spec: Option<Spec>,
}

/// The design to show, and the certificate failure to report after showing
/// it (an uncertified shaper is still plotted or simulated, for inspection,
/// with exit status 1); any other error as it is.
pub fn shown(result: Result<Design, Error>) -> Result<(Design, Option<Error>), Error> {
    match result {
        Ok(d) => Ok((d, None)),
        Err(Error::NotCertified(d)) => {
            let failure = Error::NotCertified(d.clone());
            Ok((*d, Some(failure)))
        }
        Err(e) => Err(e),
    }
}

impl SourceArgs {
    /// The built-in request, with `frequency` standing in for a missing
    /// `--frequency` (`None`: the flag is required).
    pub fn request(&self, default_frequency: Option<f64>) -> Result<Option<BuiltinRequest>, Error> {
        let Some(name) = &self.builtin else {
            return Ok(None);
        };
        let family: Family = name.parse()?;
        let frequency = self
            .frequency
            .or(default_frequency)
            .ok_or_else(|| Error::Usage {
                message: "--builtin needs --frequency".into(),
                help: "give the mode's frequency in Hz, e.g. --frequency 50".into(),
            })?;
        let mut req =
            BuiltinRequest::new(family, frequency).with_damping(self.damping.unwrap_or(0.0));
        req.limit = self.limit;
        req.humps = self.humps;
        req.fit = self.fit.map(|FitArg::Paper| PublishedFit::Paper);
        Ok(Some(req))
    }

    /// Designs the shaper under `options` (see [`SourceArgs::request`] for
    /// `default_frequency`).
    pub fn design(&self, options: RunOptions, default_frequency: Option<f64>) -> Sourced {
        let failed = |e: Error| Sourced {
            result: Err(e),
            spec: None,
        };
        match (self.request(default_frequency), &self.spec) {
            (Err(e), _) => failed(e),
            (Ok(Some(req)), _) => Sourced {
                result: builtin::builtin_with(&req, options).and_then(Design::certified),
                spec: None,
            },
            (Ok(None), Some(path)) => match inshape::spec::load(path) {
                Ok(spec) => Sourced {
                    result: design_with(&spec, &options).and_then(Design::certified),
                    spec: Some(spec),
                },
                Err(e) => failed(e.into()),
            },
            (Ok(None), None) => failed(Error::Usage {
                message: "give a spec file or --builtin NAME".into(),
                help: "e.g. inshape design specs/two-hump-ei.toml".into(),
            }),
        }
    }
}
