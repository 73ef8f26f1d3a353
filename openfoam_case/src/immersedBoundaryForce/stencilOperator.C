/*---------------------------------------------------------------------------*\
  erosim: the momentum operator on the few cells of the marker stencils
\*---------------------------------------------------------------------------*/

#include "stencilOperator.H"
#include "calculatedFvPatchFields.H"

// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::ibm::stencilOperator::stencilOperator(const fvMesh& mesh)
:
    mesh_(mesh),
    // calculated on the walls; cyclic and processor patches get their own types
    scratch_
    (
        IOobject
        (
            "ibmStencilOperator",
            mesh.time().timeName(),
            mesh,
            IOobject::NO_READ,
            IOobject::NO_WRITE,
            false
        ),
        mesh,
        dimensionedVector(dimless, Zero),
        calculatedFvPatchField<vector>::typeName
    ),
    rowSlot_(mesh.nCells(), -1)
{}


// * * * * * * * * * * * * * Private Member Functions  * * * * * * * * * * * //

Foam::vector Foam::ibm::stencilOperator::diagonal
(
    const fvMatrix<vector>& eqn,
    const label celli
)
{
    vector d(eqn.diag()[celli]*vector::one);
    const polyBoundaryMesh& patches = eqn.psi().mesh().boundaryMesh();
    const label nInternal = eqn.psi().mesh().nInternalFaces();
    for (const label facei : eqn.psi().mesh().cells()[celli])
    {
        if (facei < nInternal) continue;
        const label patchi = patches.whichPatch(facei);
        const label i = facei - patches[patchi].start();
        if (i < eqn.internalCoeffs()[patchi].size())  // not on an empty patch
        {
            d += eqn.internalCoeffs()[patchi][i];
        }
    }
    return d;
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

Foam::tmp<Foam::vectorField> Foam::ibm::stencilOperator::apply
(
    const fvMatrix<vector>& eqn,
    const labelUList& cells,
    const vectorField& x
)
{
    // x across the coupled patches (the processor patches exchange it)
    vectorField& xAll = scratch_.primitiveFieldRef();
    forAll(cells, i)
    {
        xAll[cells[i]] = x[i];
    }
    scratch_.boundaryFieldRef().evaluate();

    rows_.clear();
    DynamicList<vector> Ax(3*cells.size());
    auto row = [&](const label celli) -> vector&
    {
        if (rowSlot_[celli] < 0)
        {
            rowSlot_[celli] = rows_.size();
            rows_.append(celli);
            Ax.append(Zero);
        }
        return Ax[rowSlot_[celli]];
    };

    // Diagonal and the internal faces: x_c reaches its own row and its neighbours'
    // (lduMatrix::Amul: Ax[u] += lower x[l], Ax[l] += upper x[u])
    const labelUList& own = eqn.lduAddr().lowerAddr();
    const labelUList& nei = eqn.lduAddr().upperAddr();
    const scalarField& upper = eqn.upper();
    const scalarField& lower = eqn.lower();
    const label nInternal = mesh_.nInternalFaces();
    forAll(cells, i)
    {
        const label celli = cells[i];
        row(celli) += cmptMultiply(diagonal(eqn, celli), x[i]);
        for (const label facei : mesh_.cells()[celli])
        {
            if (facei >= nInternal) continue;
            if (own[facei] == celli)
            {
                row(nei[facei]) += lower[facei]*x[i];
            }
            else
            {
                row(own[facei]) += upper[facei]*x[i];
            }
        }
    }

    // Coupled patches: -boundaryCoeffs x_neighbour (fvMatrix::addBoundarySource)
    forAll(scratch_.boundaryField(), patchi)
    {
        const fvPatchVectorField& pf = scratch_.boundaryField()[patchi];
        if (!pf.coupled()) continue;
        const tmp<vectorField> tnbr(pf.patchNeighbourField());
        const vectorField& nbr = tnbr();
        const vectorField& bc = eqn.boundaryCoeffs()[patchi];
        const labelUList& faceCells = mesh_.boundary()[patchi].faceCells();
        forAll(nbr, facei)
        {
            if (magSqr(nbr[facei]) > 0)
            {
                row(faceCells[facei]) -= cmptMultiply(bc[facei], nbr[facei]);
            }
        }
    }

    forAll(cells, i)
    {
        xAll[cells[i]] = Zero;
    }
    const scalarField& V = mesh_.V().field();
    tmp<vectorField> tresult(new vectorField(rows_.size()));
    vectorField& result = tresult.ref();
    forAll(rows_, r)
    {
        result[r] = Ax[r]/V[rows_[r]];
        rowSlot_[rows_[r]] = -1;
    }
    return tresult;
}


Foam::tmp<Foam::vectorField> Foam::ibm::stencilOperator::rowSums
(
    const fvMatrix<vector>& eqn,
    const labelUList& cells
) const
{
    const polyBoundaryMesh& patches = mesh_.boundaryMesh();
    const scalarField& upper = eqn.upper();
    const scalarField& lower = eqn.lower();
    const labelUList& own = eqn.lduAddr().lowerAddr();
    const label nInternal = mesh_.nInternalFaces();
    const scalarField& V = mesh_.V().field();
    tmp<vectorField> tsum(new vectorField(cells.size()));
    vectorField& sum = tsum.ref();
    forAll(cells, i)
    {
        const label celli = cells[i];
        vector s(diagonal(eqn, celli));
        for (const label facei : mesh_.cells()[celli])
        {
            if (facei < nInternal)
            {
                s += (own[facei] == celli ? upper[facei] : lower[facei])*vector::one;
                continue;
            }
            const label patchi = patches.whichPatch(facei);
            const label f = facei - patches[patchi].start();
            if (scratch_.boundaryField()[patchi].coupled())
            {
                s -= eqn.boundaryCoeffs()[patchi][f];
            }
        }
        sum[i] = s/V[celli];
    }
    return tsum;
}


// ************************************************************************* //
