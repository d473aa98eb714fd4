    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <TestA/>
            <TestB/>
            <AlwaysFailure/>
            <TestC/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
