/*---------------------------------------------------------------------------*\
  erosim: regularized delta stencils of the immersed-boundary markers
\*---------------------------------------------------------------------------*/

#include "deltaStencil.H"
#include "volFields.H"
#include "DynamicList.H"

#include <cmath>

// * * * * * * * * * * * * * * * * Helpers * * * * * * * * * * * * * * * * * //

namespace
{
    //- Lattice coordinates beyond this are outside any mesh: such a marker (one
    //  that a runaway velocity carried away, or NaN) gets no stencil, where the
    //  cast of its index to a label would be undefined
    constexpr Foam::scalar farLattice = 1e9;

    bool finite(const Foam::vector& x)
    {
        return std::isfinite(x.x()) && std::isfinite(x.y()) && std::isfinite(x.z());
    }
}

// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::ibm::deltaStencil::deltaStencil(const word& name, const fvMesh& mesh)
:
    name_(name),
    mesh_(mesh),
    periodic_(1, 1, 0),
    origin_(Zero),
    dx_(-1),
    nCells_(0, 0, 0),
    boxMin_(0, 0, 0),
    boxSize_(0, 0, 0)
{}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

Foam::scalar Foam::ibm::deltaStencil::kernel(const scalar r)
{
    // Roma, Peskin & Berger (1999), J. Comput. Phys. 153: the three-point kernel
    const scalar a = mag(r);
    if (a <= 0.5)
    {
        return (1.0 + Foam::sqrt(1.0 - 3.0*a*a))/3.0;
    }
    if (a <= 1.5)
    {
        return (5.0 - 3.0*a - Foam::sqrt(max(0.0, 1.0 - 3.0*sqr(1.0 - a))))/6.0;
    }
    return 0.0;
}


void Foam::ibm::deltaStencil::setPeriodic(const Vector<label>& periodic)
{
    periodic_ = periodic;
}


void Foam::ibm::deltaStencil::wrapPeriodic(vectorField& X) const
{
    for (direction d = 0; d < 3; ++d)
    {
        if (!periodic_[d] || nCells_[d] <= 0) continue;
        const scalar L = nCells_[d]*dx_;
        forAll(X, l)
        {
            if (!(std::abs(X[l][d]) < farLattice*L))
            {
                continue;  // far off (or NaN): no stencil in build() either
            }
            scalar s = X[l][d] - origin_[d];
            s -= L*std::floor(s/L);
            X[l][d] = origin_[d] + s;
        }
    }
}


void Foam::ibm::deltaStencil::checkLattice
(
    const vectorField& X,
    const labelList& active
)
{
    // Bounding box of the active markers
    boundBox markers;
    forAll(X, l)
    {
        if (active[l] && finite(X[l])) markers.add(X[l]);
    }
    if (markers.empty())
    {
        return;
    }
    if (dx_ > 0)
    {
        boundBox need(markers.min() - vector::one*2*dx_, markers.max() + vector::one*2*dx_);
        if (checkedBox_.contains(need.min()) && checkedBox_.contains(need.max()))
        {
            return;
        }
    }

    const boundBox meshBox(mesh_.points(), true);
    origin_ = meshBox.min();
    const scalar margin = 3*Foam::cbrt(gMax(mesh_.V().field()));
    point lo(markers.min() - vector::one*margin), hi(markers.max() + vector::one*margin);
    for (direction d = 0; d < 3; ++d)
    {
        if (periodic_[d])
        {
            lo[d] = meshBox.min()[d] - margin;
            hi[d] = meshBox.max()[d] + margin;
        }
    }
    const boundBox region(lo, hi);

    // Every cell whose centre is in the region must be a cube of one size; the lattice
    // from the whole box: dx = span/n is exact to the written points' precision, where a
    // single cell's size carries their round-off into every index
    scalar hMin = GREAT;
    const DynamicList<label> cells(uniformCells(region, hMin));
    for (direction d = 0; d < 3; ++d)
    {
        nCells_[d] = label(std::floor(meshBox.span()[d]/hMin + 0.5));
    }
    dx_ = meshBox.span().x()/nCells_.x();
    indexCells(cells);
    checkedBox_ = boundBox(lo + vector::one*margin/3, hi - vector::one*margin/3);
    Info<< name_ << ": uniform cubic mesh near the markers, dx = " << dx_
        << ", lattice " << nCells_ << endl;
}


Foam::DynamicList<Foam::label> Foam::ibm::deltaStencil::uniformCells
(
    const boundBox& region,
    scalar& hMin
) const
{
    // The cells whose centre is in the region, each refused unless a cube, all of one size
    // (hMin, over every rank)
    const vectorField& C = mesh_.C().primitiveField();
    const labelListList& cellPoints = mesh_.cellPoints();
    DynamicList<label> cells;
    scalar hMax = 0;
    label bad = -1;
    vector badSize(Zero);
    forAll(C, celli)
    {
        if (!region.contains(C[celli])) continue;
        cells.append(celli);
        const boundBox cb(mesh_.points(), cellPoints[celli], false);
        const vector s(cb.span());
        const scalar h = cmptMax(s), hl = cmptMin(s);
        const scalar vol = mesh_.V()[celli];
        if ((h - hl) > 1e-6*h || mag(vol - h*h*h) > 1e-6*vol)
        {
            bad = celli;
            badSize = s;
        }
        hMin = min(hMin, hl);
        hMax = max(hMax, h);
    }
    reduce(hMin, minOp<scalar>());
    reduce(hMax, maxOp<scalar>());
    label anyBad = (bad >= 0);
    reduce(anyBad, maxOp<label>());
    if (anyBad || hMax - hMin > 1e-6*hMax)
    {
        FatalErrorInFunction
            << "the mesh is not uniform and cubic where the markers are: the kernel "
            << "conserves force and torque only on cells dx = dy = dz of one size. ";
        if (bad >= 0)
        {
            FatalError
                << "Cell " << bad << " at " << C[bad] << " has size " << badSize << ". ";
        }
        FatalError
            << "Cell sizes near the markers range from " << hMin << " to " << hMax
            << "; use a uniform blockMesh with cubic cells (erosim case does)."
            << exit(FatalError);
    }
    return cells;
}


void Foam::ibm::deltaStencil::indexCells(const labelUList& cells)
{
    // Lattice indices of the region's cells
    const vectorField& C = mesh_.C().primitiveField();
    Vector<label> lo_(labelMax, labelMax, labelMax), hi_(-1, -1, -1);
    List<Vector<label>> ijk(cells.size());
    forAll(cells, i)
    {
        const vector xi((C[cells[i]] - origin_)/dx_ - 0.5*vector::one);
        for (direction d = 0; d < 3; ++d)
        {
            const label k = label(std::floor(xi[d] + 0.5));
            if (mag(xi[d] - k) > 1e-4)
            {
                FatalErrorInFunction
                    << "cell centre " << C[cells[i]] << " is not on the lattice of "
                    << "spacing " << dx_ << " from " << origin_
                    << ": the mesh must be one uniform block" << exit(FatalError);
            }
            ijk[i][d] = k;
            lo_[d] = min(lo_[d], k);
            hi_[d] = max(hi_[d], k);
        }
    }
    boxMin_ = cells.empty() ? Vector<label>(0, 0, 0) : lo_;
    for (direction d = 0; d < 3; ++d)
    {
        boxSize_[d] = cells.empty() ? 0 : hi_[d] - lo_[d] + 1;
    }
    localIndex_.setSize(boxSize_.x()*boxSize_.y()*boxSize_.z());
    localIndex_ = -1;
    forAll(cells, i)
    {
        const Vector<label> r(ijk[i] - boxMin_);
        localIndex_[r.x() + boxSize_.x()*(r.y() + boxSize_.y()*r.z())] = cells[i];
    }
}


void Foam::ibm::deltaStencil::build
(
    const vectorField& X,
    const labelList& active
)
{
    const label n = X.size();
    stencilStart_.setSize(n + 1);
    if (slotOf_.size() != mesh_.nCells())
    {
        slotOf_.setSize(mesh_.nCells());
        slotOf_ = -1;
    }
    for (const label celli : cells_)
    {
        slotOf_[celli] = -1;
    }
    DynamicList<label> stencilCells(8*n/Pstream::nProcs() + 64);
    DynamicList<label> slots(27*n/Pstream::nProcs() + 64);
    DynamicList<scalar> weights(27*n/Pstream::nProcs() + 64);
    scalar w[3][4];
    label idx[3][4];
    forAll(X, l)
    {
        stencilStart_[l] = slots.size();
        if (!active[l] || localIndex_.empty()) continue;
        const vector xi((X[l] - origin_)/dx_);
        if
        (
            !(std::abs(xi.x()) < farLattice)
         || !(std::abs(xi.y()) < farLattice)
         || !(std::abs(xi.z()) < farLattice)
        )
        {
            continue;
        }
        for (direction d = 0; d < 3; ++d)
        {
            const label m = label(std::floor(xi[d] - 0.5));
            for (label a = 0; a < 4; ++a)
            {
                label i = m - 1 + a;
                w[d][a] = kernel(i + 0.5 - xi[d]);
                if (periodic_[d])
                {
                    i = ((i % nCells_[d]) + nCells_[d]) % nCells_[d];
                }
                i -= boxMin_[d];
                idx[d][a] = (i >= 0 && i < boxSize_[d]) ? i : -1;
            }
        }
        for (label c = 0; c < 4; ++c)
        {
            if (idx[2][c] < 0 || w[2][c] == 0) continue;
            for (label b = 0; b < 4; ++b)
            {
                if (idx[1][b] < 0 || w[1][b] == 0) continue;
                for (label a = 0; a < 4; ++a)
                {
                    if (idx[0][a] < 0 || w[0][a] == 0) continue;
                    const label celli = localIndex_
                    [
                        idx[0][a] + boxSize_.x()*(idx[1][b] + boxSize_.y()*idx[2][c])
                    ];
                    if (celli >= 0)
                    {
                        if (slotOf_[celli] < 0)
                        {
                            slotOf_[celli] = stencilCells.size();
                            stencilCells.append(celli);
                        }
                        slots.append(slotOf_[celli]);
                        weights.append(w[0][a]*w[1][b]*w[2][c]);
                    }
                }
            }
        }
    }
    stencilStart_[n] = slots.size();
    stencilSlot_.transfer(slots);
    stencilWeight_.transfer(weights);
    cells_.transfer(stencilCells);
}


void Foam::ibm::deltaStencil::spread
(
    const vectorField& markerForce,
    const scalarField& markerVolume,
    vectorField& stencilCellForce
) const
{
    // (3.39): f_ijk = sum_l F_l delta(x_ijk - X_l) dV_l, delta = weight/dx^3
    const scalar rdV = 1.0/(dx_*dx_*dx_);
    forAll(markerForce, l)
    {
        const vector Fl(markerForce[l]*markerVolume[l]*rdV);
        for (label s = stencilStart_[l]; s < stencilStart_[l + 1]; ++s)
        {
            stencilCellForce[stencilSlot_[s]] += stencilWeight_[s]*Fl;
        }
    }
}


// ************************************************************************* //
