//! The sweep's scheduler: members in chunks of warm starts, chunks in
//! parallel waves, certificates as tasks of their own.

use std::sync::OnceLock;

use super::request::{usage, SweepRow};
use crate::builtin::{self, BuiltinRequest, Family};
use crate::certify::{certify, Certificate, PeriodShaper, Requirements};
use crate::compile::{self, Compiled};
use crate::error::Error;
use crate::hybrid::solve_exact;
use crate::model::Model;
use crate::model::{ExactModel, Seed};
use crate::shaper::Shaper;
use crate::solve::{Control, Progress, SolveReport};

/// Members solved in order from one cold start, each warm-started from the
/// one before: the unit of work of a parallel sweep. Fixed rather than
/// derived from the thread count, so that every member's numbers are the
/// same for any number of threads.
pub(crate) const CHUNK: usize = 16;

/// One chunk's members with their dampings, up to and including the first
/// that could not be solved.
type Chunk = Vec<(f64, Result<SweepRow, Error>)>;

/// Solves the chunks in parallel (rayon, in the current thread pool) and
/// returns them in order. They run in waves of a few chunks per thread, after
/// each of which the calling thread reports progress.
pub(super) fn solve_chunks(
    family: Family,
    tasks: &[(Option<f64>, &[f64])],
    members: usize,
    control: Control<'_>,
) -> Vec<Chunk> {
    let wave = 4 * rayon::current_num_threads().max(1);
    let mut out = Vec::with_capacity(tasks.len());
    let mut done = 0;
    for batch in tasks.chunks(wave) {
        let solved = solve_wave(family, batch, control);
        done += solved
            .iter()
            .flatten()
            .filter(|(_, member)| member.is_ok())
            .count();
        control.report(Progress::Members {
            done,
            total: members,
        });
        out.extend(solved);
    }
    out
}

/// One wave of chunks: the chains of warm starts in parallel, and each
/// solved member's certificate as a task of its own, spawned as soon as the
/// member is solved (no warm start needs it). A thread whose chains are done
/// certifies the members of the others, so the wave ends about together on
/// every thread; every number is what the chain alone would give.
fn solve_wave(family: Family, batch: &[(Option<f64>, &[f64])], control: Control<'_>) -> Vec<Chunk> {
    let rows: Vec<Vec<OnceLock<SweepRow>>> = batch
        .iter()
        .map(|(_, dampings)| dampings.iter().map(|_| OnceLock::new()).collect())
        .collect();
    let mut chains: Vec<Vec<(f64, Result<(), Error>)>> = batch.iter().map(|_| Vec::new()).collect();
    rayon::scope(|scope| {
        for ((chain, rows), &(limit, dampings)) in chains.iter_mut().zip(&rows).zip(batch) {
            scope.spawn(move |scope| {
                *chain = solve_chunk(family, limit, dampings, control, &mut |k, member| {
                    scope.spawn(move |_| {
                        let _ = rows[k].set(member.certified());
                    });
                });
            });
        }
    });
    chains
        .into_iter()
        .zip(rows)
        .map(|(chain, rows)| {
            chain
                .into_iter()
                .zip(rows)
                .map(|((z, result), row)| {
                    let row = |()| row.into_inner().expect("the scope ran every certificate");
                    (z, result.map(row))
                })
                .collect()
        })
        .collect()
}

/// Solves `dampings` in order, each member warm-started from the one before,
/// up to and including the first that could not be solved; the `k`-th
/// solved member goes to `certify(k, member)`.
fn solve_chunk(
    family: Family,
    limit: Option<f64>,
    dampings: &[f64],
    control: Control<'_>,
    certify: &mut dyn FnMut(usize, Member),
) -> Vec<(f64, Result<(), Error>)> {
    let mut warm: Option<(ExactModel, Vec<f64>)> = None;
    let mut out = Vec::with_capacity(dampings.len());
    for (k, &z) in dampings.iter().enumerate() {
        let result = if control.expired() {
            Err(Error::Solve(control.stopped(0)))
        } else {
            member(family, z, limit, &mut warm, control)
        };
        let failed = result.is_err();
        out.push((z, result.map(|m| certify(k, m))));
        if failed {
            break;
        }
    }
    out
}

/// A solved member, its certificate possibly still to make.
struct Member {
    damping: f64,
    shaper: Shaper,
    report: Option<SolveReport>,
    check: Check,
}

/// A member's certificate: made with its design (a closed form, certified
/// by the built-in), or still to make against its spec's requirements.
enum Check {
    Made(Certificate),
    Due(Requirements),
}

impl Member {
    fn certified(self) -> SweepRow {
        let certificate = match self.check {
            Check::Made(certificate) => certificate,
            Check::Due(requirements) => certify(
                &PeriodShaper::from_periods(self.shaper.clone()),
                &requirements,
            ),
        };
        SweepRow {
            damping: self.damping,
            shaper: self.shaper,
            certificate,
            report: self.report,
        }
    }
}

/// One member: a closed form, or the exact system warm-started from `warm`
/// (the previous member's model and solution), which it then replaces.
fn member(
    family: Family,
    damping: f64,
    limit: Option<f64>,
    warm: &mut Option<(ExactModel, Vec<f64>)>,
    control: Control<'_>,
) -> Result<Member, Error> {
    if !matches!(family, Family::Ei(_)) {
        // A closed form that fails its spec is an error, not a row.
        let d = builtin::builtin(&BuiltinRequest::new(family, 1.0).with_damping(damping))?
            .certified()?;
        return Ok(Member {
            damping,
            shaper: d.shaper,
            report: None,
            check: Check::Made(d.certificate),
        });
    }
    let spec = builtin::spec_for(family, 1.0, damping, limit).validated()?;
    let Compiled {
        model: Model::Exact(mut problem),
        requirements,
    } = compile::compile(&spec)?
    else {
        return Err(usage(
            "the family did not compile to one exact system".into(),
            "report this as a bug",
        ));
    };
    let defaults = problem.seeds.clone();
    let solution = match warm.take() {
        Some((model, x)) => {
            problem.seeds = vec![Seed {
                start: Some(model),
                x,
            }];
            problem.first_acceptable = true;
            // Fall back to the compiler's own seeds if the warm start fails;
            // if both fail, the warm start's error says where the family
            // ends along the sweep.
            solve_exact(&problem, control).or_else(|warm_error| {
                if control.expired() {
                    return Err(control.stopped(0));
                }
                problem.seeds = defaults;
                solve_exact(&problem, control).map_err(|_| warm_error)
            })?
        }
        None => solve_exact(&problem, control)?,
    };
    let p = &solution.point;
    *warm = Some((
        problem.model.clone(),
        problem.model.pack(&p.times, &p.amplitudes, &p.frequencies),
    ));
    Ok(Member {
        damping,
        shaper: solution.shaper,
        report: Some(solution.report),
        check: Check::Due(requirements),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::certify::requirements;
    use crate::solve::RunOptions;
    use crate::sweep::{sweep, SweepRequest};

    /// Every member's certificate is the one a fresh certificate of its
    /// shaper against its family's spec gives, number for number.
    #[test]
    fn members_carry_the_certificates_of_their_specs() {
        let req = SweepRequest::new(Family::Ei(3), vec![0.0, 0.06, 0.12, 0.18]);
        let sweeps = sweep(&req, &RunOptions::default()).unwrap();
        let members = sweeps[0].rows.iter().chain(&sweeps[0].midpoints);
        assert_eq!(members.clone().count(), 7);
        for row in members {
            assert!(row.certificate.passed, "damping {}", row.damping);
            let spec = builtin::spec_for(Family::Ei(3), 1.0, row.damping, None)
                .validated()
                .unwrap();
            let fresh = certify(
                &PeriodShaper::from_periods(row.shaper.clone()),
                &requirements(&spec),
            );
            assert_eq!(fresh, row.certificate);
        }
    }
}
