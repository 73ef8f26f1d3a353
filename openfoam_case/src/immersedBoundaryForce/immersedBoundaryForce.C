/*---------------------------------------------------------------------------*\
  erosim: immersed-boundary force for pimpleFoam (OpenFOAM v1912)
\*---------------------------------------------------------------------------*/

#include "immersedBoundaryForce.H"
#include "fvMatrices.H"
#include "fvcGrad.H"
#include "addToRunTimeSelectionTable.H"

// * * * * * * * * * * * * * * Static Data Members * * * * * * * * * * * * * //

namespace Foam
{
namespace fv
{
    defineTypeNameAndDebug(immersedBoundaryForce, 0);
    addToRunTimeSelectionTable(option, immersedBoundaryForce, dictionary);
}
}


namespace
{
    //- The velocity components a marker holds, by its active flag: 2 the tangential
    //  ones (x, y), any other non-zero flag all three
    inline Foam::vector heldComponents(const Foam::label flag, const Foam::vector& v)
    {
        return flag == 2 ? Foam::vector(v.x(), v.y(), 0) : v;
    }
}


// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::fv::immersedBoundaryForce::immersedBoundaryForce
(
    const word& sourceName,
    const word& modelType,
    const dictionary& dict,
    const fvMesh& mesh
)
:
    option(sourceName, modelType, dict, mesh),
    nIterations_(3),
    markerSource_("file"),
    markerFile_(),
    computeResidual_(true),
    exactPredictor_(true),
    predictedGuess_(true),
    log_(false),
    markers_(sourceName, mesh),
    stencil_(sourceName, mesh),
    operator_(mesh)
{
    read(dict);
    if (fieldNames_.size() != 1)
    {
        FatalIOErrorInFunction(dict)
            << "fields: expected the velocity field only, e.g. (U)" << exit(FatalIOError);
    }
    applied_.setSize(fieldNames_.size(), false);

    if (markerSource_ == "file")
    {
        markers_.readMarkerFile(markerFile_);
    }
    else if (markerSource_ == "coupler")
    {
        markers_.connect(coeffs_.subDict("coupling"));
    }
    else
    {
        FatalIOErrorInFunction(dict)
            << "markerSource '" << markerSource_ << "': expected file or coupler"
            << exit(FatalIOError);
    }
    markers_.openForceFile();

    Info<< name_ << ": " << nIterations_ << " multidirect iterations, markers from "
        << markerSource_ << ", initial guess " << (predictedGuess_ ? "predicted" : "previous")
        << endl;
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

void Foam::fv::immersedBoundaryForce::constrain
(
    fvMatrix<vector>& eqn,
    const label fieldi
)
{
    ibm::stepTimers& timers = markers_.timers();
    timers.startCall();
    markers_.beginStep();

    const label nActive = markers_.nActive();
    if (nActive == 0)
    {
        return;
    }
    volVectorField& U = const_cast<volVectorField&>(eqn.psi());
    const scalar dt = mesh_.time().deltaTValue();
    const vector drag(baseDrag(U));  // the step's start (the last step's solution)

    // 1. predicted velocity without the IBM force (u* of 3.32)
    double lap = ibm::stepTimers::now();
    vectorField Uprevious, Ujacobi;
    vectorField& Ustar = predict(eqn, Uprevious, Ujacobi);
    lap = timers.lap(ibm::stepTimers::predictor, lap);

    vectorField X(markers_.positions());
    stencil_.wrapPeriodic(X);
    stencil_.checkLattice(X, markers_.active());
    stencil_.build(X, markers_.active());
    lap = timers.lap(ibm::stepTimers::stencil, lap);

    // 2. multidirect iterations (3.37-3.40)
    vectorField du(stencil_.cells().size(), Zero);
    vectorField Fm(markers_.size(), Zero);
    const scalar residual = multidirect(Ustar, dt, du, Fm);
    lap = timers.lap(ibm::stepTimers::iterations, lap);

    // 3. the source that makes the implicit predictor give u* + du exactly, the solver's
    //    initial guess, and the reaction on the body per marker
    const vectorField rowSum(addSource(eqn, du));
    leaveGuess(U, Uprevious, Ujacobi);
    const vectorField force(reaction(Fm, rowSum, dt));
    timers.lap(ibm::stepTimers::source, lap);
    const vector total(markers_.recordStep(force, residual, nActive, drag));
    if (log_)
    {
        Info<< name_ << ": " << nActive << " markers, force on body " << total
            << ", no-slip residual " << residual << endl;
    }
}


Foam::vectorField& Foam::fv::immersedBoundaryForce::predict
(
    fvMatrix<vector>& eqn,
    vectorField& Uprevious,
    vectorField& Ujacobi
) const
{
    // in U itself after the predictor's solve (which starts from the previous U, kept in
    // Uprevious unless the guess is the prediction), else one Jacobi sweep in Ujacobi
    volVectorField& U = const_cast<volVectorField&>(eqn.psi());
    const volScalarField& p = mesh_.lookupObject<volScalarField>("p");
    if (exactPredictor_)
    {
        if (!predictedGuess_)
        {
            Uprevious = U.primitiveField();
        }
        fvVectorMatrix predictor(eqn);
        solve(predictor == -fvc::grad(p));
        return U.primitiveFieldRef();
    }
    const scalarField rA(1.0/eqn.A()().primitiveField());
    Ujacobi = (eqn.H()().primitiveField() - fvc::grad(p)().primitiveField())*rA;
    return Ujacobi;
}


Foam::scalar Foam::fv::immersedBoundaryForce::multidirect
(
    vectorField& Ustar,
    const scalar dt,
    vectorField& du,
    vectorField& Fm
)
{
    // F_l = (U_l - U_l*)/dt, u* += dt f, on the stencil cells (f is zero elsewhere); returns
    // the no-slip residual after them (0 unless computed)
    const vectorField& Um = markers_.velocities();
    const scalarField& dVm = markers_.volumes();
    const labelList& active = markers_.active();
    const labelList& cells = stencil_.cells();
    vectorField dF(markers_.size(), Zero);
    for (label s = 0; s < nIterations_; ++s)
    {
        const vectorField Ul(stencil_.interpolate(Ustar));
        forAll(dF, l)
        {
            dF[l] = active[l] ? heldComponents(active[l], Um[l] - Ul[l])/dt : Zero;
        }
        Fm += dF;
        vectorField df(cells.size(), Zero);
        stencil_.spread(dF, dVm, df);
        forAll(cells, i)
        {
            du[i] += dt*df[i];
            Ustar[cells[i]] += dt*df[i];
        }
    }
    scalar residual = 0;
    if (computeResidual_)
    {
        const vectorField Ul(stencil_.interpolate(Ustar));
        forAll(Ul, l)
        {
            if (active[l])
            {
                residual = max(residual, mag(heldComponents(active[l], Um[l] - Ul[l])));
            }
        }
    }
    return residual;
}


Foam::vectorField Foam::fv::immersedBoundaryForce::addSource
(
    fvMatrix<vector>& eqn,
    const vectorField& du
)
{
    // A du / V (with the matrix's own coupling across cyclic and processor patches) into
    // the equation's source; returns the row sums A 1 / V that weigh each marker's share
    const labelList& cells = stencil_.cells();
    const vectorField source(operator_.apply(eqn, cells, du));
    const labelList& rows = operator_.rows();
    const scalarField& V = mesh_.V().field();
    forAll(rows, r)
    {
        eqn.source()[rows[r]] += V[rows[r]]*source[r];
    }
    return operator_.rowSums(eqn, cells);
}


void Foam::fv::immersedBoundaryForce::leaveGuess
(
    volVectorField& U,
    const vectorField& Uprevious,
    const vectorField& Ujacobi
) const
{
    // The initial guess of the solver's own momentum predictor: u* + du, its answer up to
    // the solver's tolerance (predicted), or the previous U
    if (predictedGuess_)
    {
        if (!exactPredictor_)
        {
            U.primitiveFieldRef() = Ujacobi;
        }
        U.correctBoundaryConditions();
    }
    else if (exactPredictor_)
    {
        U.primitiveFieldRef() = Uprevious;
        U.correctBoundaryConditions();
    }
}


Foam::vectorField Foam::fv::immersedBoundaryForce::reaction
(
    const vectorField& Fm,
    const vectorField& rowSum,
    const scalar dt
) const
{
    // The force of the fluid on the body, per marker. Marker l adds dt F_l dV_l w_lc / dx^3
    // to du_c, whose share of sum(A du) is that times the row sum (A 1)_c V_c, with
    // V_c = dx^3 (for backward time stepping about 1.5/dt).
    const scalarField& dVm = markers_.volumes();
    const vectorField rowSumAtMarker(stencil_.interpolateFromStencilCells(rowSum));
    vectorField force(Fm.size());
    forAll(force, l)
    {
        force[l] = -dt*dVm[l]*cmptMultiply(Fm[l], rowSumAtMarker[l]);
    }
    return force;
}


Foam::vector Foam::fv::immersedBoundaryForce::baseDrag(const volVectorField& U) const
{
    vector drag(Zero);
    if (basePatches_.size())
    {
        const dictionary& transport =
            mesh_.lookupObject<IOdictionary>("transportProperties");
        const scalar nu = dimensionedScalar("nu", dimViscosity, transport).value();
        for (const label patchi : basePatches_)
        {
            const fvPatchVectorField& Up = U.boundaryField()[patchi];
            const vectorField n(Up.patch().nf());
            const vectorField shear(-nu*Up.snGrad());  // of the fluid on the wall
            drag += sum((shear - n*(n & shear))*Up.patch().magSf());
        }
        reduce(drag, sumOp<vector>());  // every rank has the same baseWalls
    }
    return drag;
}


bool Foam::fv::immersedBoundaryForce::read(const dictionary& dict)
{
    if (!option::read(dict))
    {
        return false;
    }
    coeffs_.readEntry("fields", fieldNames_);
    nIterations_ = coeffs_.getOrDefault<label>("nIterations", 3);
    if (nIterations_ < 1)
    {
        FatalIOErrorInFunction(coeffs_)
            << "nIterations " << nIterations_ << ": expected at least 1"
            << exit(FatalIOError);
    }
    markerSource_ = coeffs_.get<word>("markerSource");
    if (markerSource_ == "file")
    {
        markerFile_ = coeffs_.get<fileName>("markerFile");
    }
    stencil_.setPeriodic
    (
        coeffs_.getOrDefault<Vector<label>>("periodic", Vector<label>(1, 1, 0))
    );
    computeResidual_ = coeffs_.getOrDefault<bool>("residual", true);
    const word predictor(coeffs_.getOrDefault<word>("predictor", "solve"));
    if (predictor != "solve" && predictor != "jacobi")
    {
        FatalIOErrorInFunction(coeffs_)
            << "predictor '" << predictor << "': expected solve (the momentum predictor "
            << "without the IBM force, exact) or jacobi (one Jacobi sweep, cheaper)"
            << exit(FatalIOError);
    }
    exactPredictor_ = (predictor == "solve");
    const word guess(coeffs_.getOrDefault<word>("initialGuess", "predicted"));
    if (guess != "predicted" && guess != "previous")
    {
        FatalIOErrorInFunction(coeffs_)
            << "initialGuess '" << guess << "': expected predicted (the solver's momentum "
            << "predictor starts from u* + du, its answer to the solver's tolerance) or "
            << "previous (from the previous U)" << exit(FatalIOError);
    }
    predictedGuess_ = (guess == "predicted");
    log_ = coeffs_.getOrDefault<bool>("log", false);
    const wordList walls(coeffs_.getOrDefault<wordList>("baseWalls", wordList()));
    basePatches_.setSize(walls.size());
    forAll(walls, i)
    {
        basePatches_[i] = mesh_.boundaryMesh().findPatchID(walls[i]);
        if (basePatches_[i] < 0)
        {
            FatalIOErrorInFunction(coeffs_)
                << "baseWalls: no patch " << walls[i] << " in the mesh (its patches: "
                << mesh_.boundaryMesh().names() << ")" << exit(FatalIOError);
        }
    }
    return true;
}


// ************************************************************************* //
