/*---------------------------------------------------------------------------*\
  erosim: regularized delta stencils of the immersed-boundary markers
\*---------------------------------------------------------------------------*/

#include "deltaStencil.H"

// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

template<class Type>
Foam::tmp<Foam::Field<Type>> Foam::ibm::deltaStencil::interpolate
(
    const Field<Type>& cellValues
) const
{
    // (3.37): U_l = sum_ijk u_ijk delta(x_ijk - X_l) dV_e, weight = delta dV_e
    tmp<Field<Type>> tU(new Field<Type>(nMarkers(), Zero));
    Field<Type>& U = tU.ref();
    forAll(U, l)
    {
        for (label s = stencilStart_[l]; s < stencilStart_[l + 1]; ++s)
        {
            U[l] += stencilWeight_[s]*cellValues[cells_[stencilSlot_[s]]];
        }
    }
    Pstream::listCombineGather(U, plusEqOp<Type>());
    Pstream::listCombineScatter(U);
    return tU;
}


template<class Type>
Foam::tmp<Foam::Field<Type>>
Foam::ibm::deltaStencil::interpolateFromStencilCells
(
    const Field<Type>& stencilCellValues
) const
{
    tmp<Field<Type>> tU(new Field<Type>(nMarkers(), Zero));
    Field<Type>& U = tU.ref();
    forAll(U, l)
    {
        for (label s = stencilStart_[l]; s < stencilStart_[l + 1]; ++s)
        {
            U[l] += stencilWeight_[s]*stencilCellValues[stencilSlot_[s]];
        }
    }
    Pstream::listCombineGather(U, plusEqOp<Type>());
    Pstream::listCombineScatter(U);
    return tU;
}


// ************************************************************************* //
