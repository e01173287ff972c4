//! Problem sizes at compile time for the common cases (nu = 1, nx = 2..=6, and the
//! footstep-adapting (5, 3) and (6, 3)), at run time otherwise: the kernels are written once over [`Sz`] and monomorphised.

pub(super) trait Sz: Copy {
    fn nx(self) -> usize;
    fn nu(self) -> usize;
}

#[derive(Clone, Copy)]
pub(super) struct Fixed<const NX: usize, const NU: usize>;

impl<const NX: usize, const NU: usize> Sz for Fixed<NX, NU> {
    #[inline(always)]
    fn nx(self) -> usize {
        NX
    }
    #[inline(always)]
    fn nu(self) -> usize {
        NU
    }
}

#[derive(Clone, Copy)]
pub(super) struct Dyn {
    pub(super) nx: usize,
    pub(super) nu: usize,
}

impl Sz for Dyn {
    #[inline(always)]
    fn nx(self) -> usize {
        self.nx
    }
    #[inline(always)]
    fn nu(self) -> usize {
        self.nu
    }
}

/// Runs `$body` with `$sz` bound to the monomorphised size of `$dims` (module docs, Speed).
macro_rules! with_size {
    ($dims:expr, $sz:ident => $body:expr) => {
        match ($dims.nx, $dims.nu) {
            (2, 1) => {
                let $sz = Fixed::<2, 1>;
                $body
            }
            (3, 1) => {
                let $sz = Fixed::<3, 1>;
                $body
            }
            (4, 1) => {
                let $sz = Fixed::<4, 1>;
                $body
            }
            (5, 1) => {
                let $sz = Fixed::<5, 1>;
                $body
            }
            (6, 1) => {
                let $sz = Fixed::<6, 1>;
                $body
            }
            // Footstep-adapting QPs (`SteppingStructure`): C and E with two offsets (5, 3),
            // D and D' (6, 3).
            (5, 3) => {
                let $sz = Fixed::<5, 3>;
                $body
            }
            (6, 3) => {
                let $sz = Fixed::<6, 3>;
                $body
            }
            (nx, nu) => {
                let $sz = Dyn { nx, nu };
                $body
            }
        }
    };
}
